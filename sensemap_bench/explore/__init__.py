"""Exploration: A*/Dijkstra planning, frontiers, the episode runner, the SenseMap explorer, metrics.

* ``astar``: ``inflate``, ``astar``, ``distance_field`` (8-connected, √2 diagonals, no corner cutting).
* ``frontiers``: ``frontier_mask``, ``label_clusters``, ``find_clusters`` → ``Clusters``.
* ``frontier_explorer``: ``FrontierExplorerBase`` (shared planning); ``baselines.frontier.FrontierExplorer`` (Yamauchi).
* ``sensemap_explorer``: ``SenseMapExplorer`` (Alg. 1, Eq. 6), ``eq7_terms`` (Eq. 7), ``GroundTruthPredictor``.
* ``predictor``: ``load_predictor`` / ``ModelPredictor`` (trained models as explorer callables).
* ``episode``: ``run_episode`` (Alg. 2) → ``EpisodeResult``; ``EpisodeSettings``; ``StepState`` hook.
* ``episode_metrics``: ρ (Eq. 11), RA (Eq. 12), coverage curves and aggregates.
* ``episode_pictures``: the Fig. 6 final-maps PNG and the run's coverage plot.
"""
