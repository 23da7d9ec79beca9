# The paper's published values, printed beside ours by the report (`make report`) and the stats task.
#
# Paper: H. Gao, H. Que, K. Li, et al., "Mapping at First Sense: A Lightweight Neural Network-Based
# Indoor Structures Prediction Method for Robot Autonomous Exploration", arXiv:2504.04061v1 (IJCNN 2025).
#
# Data, not code: one key per table; inside a table one key per row (the row ids of
# sensemap_bench/report/schema.py) and one key per column. Every value names its table, row and the
# line of ../shared/paper/sensemap-paper.tex it is read from. `not reported` = the paper prints "-" in
# that cell; `null` would be a value not available to us (none is left: Tables 1-6 are complete).
#
# Keys owned by the report (table4, table5, table6, footnotes); the dataset task owns `dataset:` (Tables 1-3).

source: "arXiv:2504.04061v1, Gao et al., Mapping at First Sense (SenseMap)"

# Table 4: loss ablation (MSE vs hybrid Eq. 5), UNet and SenseMapNet (paper Table 4, source lines 352-369:
# row "Unet" line 362, row "SenseMapNet" line 364; columns MSE SSIM/LPIPS/FID, then Hybrid Loss SSIM/LPIPS/FID).
table4:
  unet/mse:
    ssim: 0.36     # Table 4, row Unet, MSE SSIM (line 362)
    lpips: 0.82    # Table 4, row Unet, MSE LPIPS (line 362)
    fid: 276.46    # Table 4, row Unet, MSE FID (line 362)
  unet/mix:
    # Conflicts with Table 5's UNet row (0.72 / 0.69 / 232.74), which Sec. 5.3 says is the hybrid-loss
    # UNet too: each is kept where it is published; the report footnotes it (footnotes: below).
    ssim: 0.72     # Table 4, row Unet, Hybrid Loss SSIM (line 362)
    lpips: 0.74    # Table 4, row Unet, Hybrid Loss LPIPS (line 362)
    fid: 281.99    # Table 4, row Unet, Hybrid Loss FID (line 362)
  sensemapnet/mse:
    ssim: 0.36     # Table 4, row SenseMapNet, MSE SSIM (line 364)
    lpips: 0.83    # Table 4, row SenseMapNet, MSE LPIPS (line 364)
    fid: 271.31    # Table 4, row SenseMapNet, MSE FID (line 364)
  sensemapnet/mix:
    ssim: 0.78     # Table 4, row SenseMapNet, Hybrid Loss SSIM (line 364); = Table 5 and the abstract
    lpips: 0.68    # Table 4, row SenseMapNet, Hybrid Loss LPIPS (line 364)
    fid: 239.79    # Table 4, row SenseMapNet, Hybrid Loss FID (line 364)

# Table 5: model comparison, all with the hybrid loss except LaMa-Fourier (Sec. 5.3, line 378; paper
# Table 5, source lines 380-397). Parameter counts in millions.
table5:
  lama_fourier:
    params_m: 27.04  # Table 5, row LaMa-Fourier, Params (line 387)
    ssim: 0.67       # Table 5, row LaMa-Fourier, SSIM (line 387)
    lpips: 0.40      # Table 5, row LaMa-Fourier, LPIPS (line 387)
    fid: 240.268     # Table 5, row LaMa-Fourier, FID (line 387; published with three decimals)
  unet:
    params_m: 43.57  # Table 5, row Unet, Params (line 389)
    ssim: 0.72       # Table 5, row Unet, SSIM (line 389)
    lpips: 0.69      # Table 5, row Unet, LPIPS (line 389); Table 4 hybrid says 0.74 (footnoted)
    fid: 232.74      # Table 5, row Unet, FID (line 389); Table 4 hybrid says 281.99 (footnoted)
  sensemapnet_large:
    params_m: 39.35  # Table 5, row SenseMapNetLarge, Params (line 391)
    ssim: 0.77       # Table 5, row SenseMapNetLarge, SSIM (line 391)
    lpips: 0.67      # Table 5, row SenseMapNetLarge, LPIPS (line 391)
    fid: 228.14      # Table 5, row SenseMapNetLarge, FID (line 391)
  sensemapnet:
    params_m: 14.36  # Table 5, row SenseMapNet, Params (line 393)
    ssim: 0.78       # Table 5, row SenseMapNet, SSIM (line 393); abstract (line 47)
    lpips: 0.68      # Table 5, row SenseMapNet, LPIPS (line 393); abstract (line 47)
    fid: 239.79      # Table 5, row SenseMapNet, FID (line 393); abstract (line 47)

# Table 6: exploration, 10 maps x 50 starts (Sec. 5.4, line 402; paper Table 6, source lines 423-439).
# Time in seconds; coverage rho (Eq. 11) and RA (Eq. 12) as fractions. `not reported` = the paper
# prints "-" in that cell (it has no value for it), unlike null (a value we could not read).
table6:
  frontier:
    time_s: 2335.56  # Table 6, row Frontier-base, Avg. Exploration Time (line 432); abstract (line 47)
    coverage: 0.91   # Table 6, row Frontier-base, Avg. Coverage rho (line 432)
    ra: not reported # Table 6, row Frontier-base, Avg. RA is "-" (line 432): no reconstruction
  sensemap:
    time_s: 1248.68  # Table 6, row SenseMap (line 434); abstract (line 47)
    coverage: 0.88   # Table 6, row SenseMap (line 434); abstract "coverage rate (88%)"
    ra: 0.88         # Table 6, row SenseMap (line 434); abstract "reconstruction accuracy of 88%"
  sensemap_large:
    time_s: 1166.50  # Table 6, row SenseMapLarge, Avg. Exploration Time (line 436)
    coverage: 0.90   # Table 6, row SenseMapLarge, Avg. Coverage rho (line 436)
    ra: 0.90         # Table 6, row SenseMapLarge, Avg. RA (line 436)

# Footnotes the report prints under the tables they name, with a mark on the paper cells they cite
# (`<table>.<row>.<column>`).
footnotes:
  - id: unet_hybrid_conflict
    cells: [table4.unet/mix.lpips, table4.unet/mix.fid, table5.unet.lpips, table5.unet.fid]
    text: >-
      The paper contradicts itself on UNet with the hybrid loss: Table 4 (source line 362) gives
      SSIM 0.72 / LPIPS 0.74 / FID 281.99, Table 5 (line 389; "using the hybrid loss", line 378) gives
      0.72 / 0.69 / 232.74. Each value is shown where it is published.

# SenseMapDataset statistics (paper Tables 1-3, source lines 256-305; the same numbers are in the
# dataset's README, github.com/senselabrobo/SenseMapDataset). Per sample, over all 23,049 samples
# (line 254), 640x640 crops; columns Mean, Max, Min, Std, Var.
dataset:
  reference: "Gao et al., Mapping at First Sense, Tables 1-3 (source lines 256-305)"
  crop_size: 640  # line 254: "640 x 640 pixel color maps"
  samples: {total: 23049, train: 17252, test: 5797}  # lines 254 and 309
  table1_obs_pixels:  # Table 1, pixels per observation channel
    free: {mean: 107041.81, max: 226004.0, min: 41082.0, std: 28878.11, var: 833945433.75}  # Table 1, row Free (line 264)
    unknown: {mean: 296115.86, max: 363392.0, min: 173873.0, std: 29356.15, var: 861784000.00}  # Table 1, row Uncertain (line 266)
    obstacle: {mean: 6442.32, max: 11504.0, min: 5120.0, std: 1046.59, var: 1095351.46}  # Table 1, row Obstacle (line 268)
  table2_gt_pixels:  # Table 2, ground-truth pixels
    free: {mean: 317179.25, max: 401229.0, min: 119897.0, std: 51082.56, var: 2609427612.08}  # Table 2, row Free (line 283)
    # free + obstacle = 409,600 = 640^2
    obstacle: {mean: 92420.75, max: 289703.0, min: 8371.0, std: 51082.56, var: 2609427612.08}  # Table 2, row Obstacle (line 285)
    ratio_free_obstacle: {mean: 4.97, max: 47.93, min: 0.41, std: 3.46, var: 11.98}  # Table 2, row "Radio(free/obstacle)" (line 287)
  table3_coverage:  # Table 3, observed free / ground-truth free per sample
    coverage: {mean: 0.34, max: 0.94, min: 0.11, std: 0.10, var: 0.01}  # Table 3, row Coverage (line 301)
