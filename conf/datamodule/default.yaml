# The DataModule that reads the dataset for task=train and task=evaluate
# (sensemap_bench/data/datamodule.py; the root and pin_memory are given when it is built). None of it
# is part of the dataset's identity: the same folder serves any batch size or resize.
_target_: sensemap_bench.data.datamodule.SenseMapDataModule
batch_size: 8
num_workers: 0
# side the crops are resized to for the model; null: as stored (2L)
resize: null
# share of the training maps held out for validation (carved by map)
val_fraction: 0.1
gt_threshold: 0.5
# true: decode and hash every file against the manifest before training (counts, names and sizes
# of both splits are checked on every load)
validate: false
# keep each decoded sample in memory after its first read (identical tensors, no PNG decode per epoch)
cache: true
# drop the last, smaller training batch (a batch of 1 breaks BatchNorm at the 1×1 bottleneck of small crops)
drop_last: true
seed: ${seed}
