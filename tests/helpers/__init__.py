"""What the tests share, in one place (imported as ``tests.helpers.<module>``):

- ``config``: the project's config composed with overrides (behind the ``compose`` fixture);
- ``data``: seeded fake samples and datasets written in the dataset layout;
- ``maps``: hand-made and seeded occupancy grids, and where the real floor plans are;
- ``models``: model configs, small variants of every model and the overrides of a quick fit;
- ``app``: the app run in a process of its own against an isolated root and MLflow store;
- ``warm``: those app processes forked from a server that paid the imports once;
- ``report_store``: an MLflow store holding known runs of every report table;
- ``shared``: expensive read-only inputs built once for all pytest-xdist workers.
"""
