"""Hub-cache loading of the pretrained backbones: real file names, no download, clear errors, seeding."""

import pytest
import torch

from sensemap_bench.metrics import (
    LPIPSMetric,
    MapMetrics,
    MissingWeightsError,
    backbones,
    require_weights,
    weights_tag,
)


def same_params(a: torch.nn.Module, b: torch.nn.Module) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)


def test_weights_tag():
    assert weights_tag(True) == "imagenet" and weights_tag(False) == "random"


def test_checkpoints_dir_follows_torch_home(empty_hub):
    assert backbones.checkpoints_dir() == empty_hub
    assert backbones.weights_path("vgg16") == empty_hub / "vgg16-397923af.pth"


@pytest.mark.slow
def test_real_loading_path_reads_the_files(use_fake_hub):
    """pretrained=True loads the seed-123 files (not the seed-0 init) and never tries to download."""
    files = {n: torch.load(use_fake_hub / f, weights_only=True) for n, f in backbones.WEIGHT_FILES.items()}
    vgg = backbones.vgg16_features(True, seed=0)
    alex = backbones.alexnet_features(True, seed=0)
    for net, name in ((vgg, "vgg16"), (alex, "alexnet")):
        assert {f"features.{k}": v for k, v in net.state_dict().items()}.keys() == files[name].keys()
        assert all(torch.equal(v, files[name][f"features.{k}"]) for k, v in net.state_dict().items())
        assert not any(p.requires_grad for p in net.parameters()) and not net.training
    assert not torch.equal(vgg[0].weight, backbones.vgg16_features(False, seed=0)[0].weight)
    lp = LPIPSMetric(pretrained=True)
    assert torch.equal(getattr(lp.net.net.slice2, "3").weight, files["alexnet"]["features.3.weight"])
    assert lp.weights_tag == "imagenet"
    mixed_7b = backbones.fid_inception(True).blocks[3][1]  # of the pool3 block
    assert torch.equal(
        mixed_7b.branch1x1.conv.weight, files["fid_inception"]["Mixed_7b.branch1x1.conv.weight"]
    )
    require_weights()  # all present: no error


def test_map_metrics_pretrained_in_fake_hub(use_fake_hub, maps):
    mm = MapMetrics(pretrained=True, fid=False)  # the FID trunk's loading is checked above
    mm.update(maps["gt"][:2], maps["gt"][:2], torch.zeros(2, 3, 64, 64))
    out = mm.compute()
    assert mm.weights_tag == "imagenet" and out["lpips"] == pytest.approx(0.0, abs=1e-6)


def test_missing_file_error_names_file_and_folder(empty_hub, no_download):
    for name, file in backbones.WEIGHT_FILES.items():
        with pytest.raises(MissingWeightsError) as err:
            backbones.load_checkpoint(name)
        assert file in str(err.value) and str(empty_hub) in str(err.value)
        assert "pretrained=false" in str(err.value)
    with pytest.raises(MissingWeightsError, match="alexnet-owt-7be5be79.pth"):
        LPIPSMetric(pretrained=True)
    with pytest.raises(MissingWeightsError) as err:
        require_weights()
    assert all(f in str(err.value) for f in backbones.WEIGHT_FILES.values())
    assert isinstance(err.value, FileNotFoundError)


def test_corrupt_and_mismatched_files_name_the_path(empty_hub):
    empty_hub.mkdir(parents=True)
    (empty_hub / "vgg16-397923af.pth").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="vgg16-397923af.pth: cannot read"):
        backbones.vgg16_features(True)
    torch.save({"features.0.weight": torch.zeros(1)}, empty_hub / "alexnet-owt-7be5be79.pth")
    with pytest.raises(ValueError, match="alexnet-owt-7be5be79.pth: does not match"):
        backbones.alexnet_features(True)


def test_random_backbones_are_seeded_and_leave_global_rng_alone():
    torch.manual_seed(42)
    expect = torch.rand(3)
    torch.manual_seed(42)
    a = backbones.vgg16_features(False, seed=7)
    assert torch.equal(torch.rand(3), expect)
    assert same_params(a, backbones.vgg16_features(False, seed=7))
    assert not same_params(a, backbones.vgg16_features(False, seed=8))


@pytest.mark.parametrize("build", [backbones.vgg16_features, backbones.lpips_alex, backbones.fid_inception])
def test_a_random_backbone_built_again_is_an_equal_independent_copy(build):
    first = build(False, seed=3)
    with torch.no_grad():
        next(first.parameters()).add_(1.0)  # a caller's change must not reach the next build
    again, fresh = build(False, seed=3), build(False, seed=3)
    assert again is not fresh and same_params(again, fresh) and not same_params(first, again)
    assert all(not p.requires_grad for p in again.parameters()) and not again.training
    backbones._RANDOM_BUILT.clear()
    assert same_params(build(False, seed=3), fresh)  # what the cache holds is what a fresh build makes
