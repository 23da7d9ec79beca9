"""The SenseMapDataset layout on disk: ``folders`` (names, paths, pairing), ``codec`` (PNG encode,
decode, read, write), ``manifest`` (``manifest.csv``) and ``validation`` (whole-dataset checks).

A dataset folder holds::

    train/obs/<name>.png   3-channel one-hot PNG (blue = free, green = unknown, red = obstacle, 255)
    train/gt/<name>.png    1-channel PNG, 255 = obstacle (walls, outside the building), 0 = free
    test/obs/...  test/gt/...
    manifest.csv           one row per sample (see ``SampleRecord``); optional for foreign datasets
    config.yaml            the configuration that built it (optional for foreign datasets)

This is the layout of the published SenseMapDataset, so the real data drops in unchanged. Every check
raises ``LayoutError``, whose message starts with the offending file and says what was expected. The
package exports each module's public names (``layout.read_obs``, ``layout.validate_dataset``).
"""

from sensemap_bench.data.layout.codec import (
    PNG_PARAMS,
    add_frame,
    check_gt_image,
    check_obs_image,
    decode_gt,
    decode_obs,
    decode_png,
    encode_gt,
    encode_obs,
    png_bytes,
    read_bytes,
    read_gt,
    read_obs,
    sha256_bytes,
    write_pair,
)
from sensemap_bench.data.layout.folders import (
    CONFIG,
    GT_DIR,
    MANIFEST,
    OBS_DIR,
    PNG_EXT,
    SPLITS,
    LayoutError,
    gt_path,
    list_split,
    obs_path,
    scan_layout,
)
from sensemap_bench.data.layout.manifest import (
    MANIFEST_COLUMNS,
    SampleRecord,
    manifest_text,
    maps_by_split,
    read_manifest,
    write_manifest,
)
from sensemap_bench.data.layout.validation import (
    load_index,
    validate_dataset,
)

__all__ = [
    "CONFIG",
    "GT_DIR",
    "MANIFEST",
    "MANIFEST_COLUMNS",
    "OBS_DIR",
    "PNG_EXT",
    "PNG_PARAMS",
    "SPLITS",
    "LayoutError",
    "SampleRecord",
    "add_frame",
    "check_gt_image",
    "check_obs_image",
    "decode_gt",
    "decode_obs",
    "decode_png",
    "encode_gt",
    "encode_obs",
    "gt_path",
    "list_split",
    "load_index",
    "manifest_text",
    "maps_by_split",
    "obs_path",
    "png_bytes",
    "read_bytes",
    "read_gt",
    "read_manifest",
    "read_obs",
    "scan_layout",
    "sha256_bytes",
    "validate_dataset",
    "write_manifest",
    "write_pair",
]
