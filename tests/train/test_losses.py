"""Paper losses: Eq. 3 MSE, Eq. 5 mix (≥ 10·MSE), gradients, frozen VGG, configs, hub loading."""

from pathlib import Path

import pytest
import torch
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import OmegaConf

from sensemap_bench.metrics import MissingWeightsError, backbones
from sensemap_bench.train.losses import DEFAULT_VGG16_LAYERS, MixLoss, MSELoss, PerceptualLoss

CONF = Path(__file__).resolve().parents[2] / "conf" / "loss"


@pytest.fixture(scope="module")
def mix():
    return MixLoss(pretrained=False, seed=0)


@pytest.fixture
def batch():
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(2, 1, 32, 32, generator=g)
    target = (torch.rand(2, 1, 32, 32, generator=g) > 0.7).float()
    return logits, target


def test_mse_is_eq3_on_probabilities(batch):
    logits, target = batch
    expect = ((torch.sigmoid(logits) - target) ** 2).mean()
    torch.testing.assert_close(MSELoss()(logits, target), expect)
    torch.testing.assert_close(MSELoss()(logits, target.to(torch.uint8)), expect)  # gt dtype does not matter
    assert MSELoss().weights_tag is None


def eq4_by_hand(prob: torch.Tensor, target: torch.Tensor, seed: int = 0) -> torch.Tensor:
    """Eq. 4 written out: a seeded random VGG16 of our own, both maps replicated to RGB and
    ImageNet-normalised, the mean over the four default taps of the feature MSE."""
    vgg = backbones.vgg16_features(False, seed=seed)
    taps = [backbones.VGG16_LAYERS[name] for name in ("relu1_2", "relu2_2", "relu3_3", "relu4_3")]
    mean = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)  # ImageNet statistics
    std = torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)

    def features(maps):
        x, out = (maps.expand(-1, 3, -1, -1) - mean) / std, []
        for i in range(max(taps) + 1):
            x = vgg[i](x)
            if i in taps:
                out.append(x.clone())
        return out

    with torch.no_grad():
        return torch.stack([((a - b) ** 2).mean() for a, b in zip(features(prob), features(target))]).mean()


def test_mix_is_eq5_of_eq3_and_eq4_computed_independently(mix, batch):
    logits, target = batch
    prob = torch.sigmoid(logits)
    eq3 = ((prob - target) ** 2).mean()
    eq4 = eq4_by_hand(prob, target)
    assert eq4 > 0
    t = mix.terms(logits, target)
    torch.testing.assert_close(t["mse"], eq3)
    torch.testing.assert_close(t["feat"], eq4)
    torch.testing.assert_close(mix(logits, target), 10 * eq3 + eq4)  # the paper's weights
    torch.testing.assert_close(MixLoss(w_mse=2.0, w_feat=3.0, pretrained=False, seed=0)(logits, target),
                               2 * eq3 + 3 * eq4)
    assert mix.w_mse == 10 and mix.w_feat == 1 and mix.feat.layers == DEFAULT_VGG16_LAYERS


def test_perfect_prediction_has_zero_feature_loss(mix):
    target = (torch.rand(1, 1, 32, 32) > 0.5).float()
    assert mix.feat(target, target).item() == 0.0


def test_gradient_flows_and_vgg_stays_frozen(batch):
    loss = MixLoss(pretrained=False, seed=0)
    before = {k: v.clone() for k, v in loss.feat.net.state_dict().items()}
    logits, target = batch
    logits = logits.clone().requires_grad_(True)
    head = torch.nn.Conv2d(1, 1, 1)
    opt = torch.optim.SGD([*head.parameters(), *loss.parameters()], lr=1.0)  # even if someone passes it
    loss.train()  # Lightning calls .train(); the loss network must not follow
    assert not loss.feat.net.training
    value = loss(head(logits), target)
    value.backward()
    opt.step()
    assert head.weight.grad.abs().sum() > 0 and torch.isfinite(head.weight.grad).all()
    assert not any(p.requires_grad for p in loss.parameters())
    assert all(p.grad is None for p in loss.parameters())
    after = loss.feat.net.state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)


def test_feature_term_gradient_reaches_logits(mix, batch):
    logits, target = batch
    logits = logits.clone().requires_grad_(True)
    mix.feat(torch.sigmoid(logits), target).backward()
    assert logits.grad.abs().sum() > 0


def test_loss_network_is_not_in_checkpoints(mix):
    """The frozen VGG is rebuilt, not saved: a LightningModule's checkpoint stays small and loads strictly."""
    wrapper = torch.nn.ModuleDict({"model": torch.nn.Conv2d(3, 1, 1), "loss": mix})
    sd = wrapper.state_dict()
    assert all(k.startswith("model.") for k in sd)
    wrapper.load_state_dict(sd, strict=True)
    stale = dict(sd, **{"loss.feat.net.0.weight": torch.zeros_like(mix.feat.net[0].weight)})
    wrapper.load_state_dict(stale, strict=True)  # a stale saved net is ignored, the built one kept
    assert mix.feat.net[0].weight.abs().sum() > 0


def test_seeded_and_layer_choice(batch):
    logits, target = batch
    a = MixLoss(pretrained=False, seed=5)(logits, target)
    assert torch.equal(a, MixLoss(pretrained=False, seed=5)(logits, target))
    assert not torch.equal(a, MixLoss(pretrained=False, seed=6)(logits, target))
    shallow = PerceptualLoss(layers=["relu1_2"], pretrained=False)
    assert len(shallow.net) == backbones.VGG16_LAYERS["relu1_2"] + 1
    conv = PerceptualLoss(layers=[0, "relu1_1"], pretrained=False)  # conv1_1 tapped before its ReLU
    prob = torch.sigmoid(logits)
    c = [
        conv.net[0](norm)
        for norm in ((t.expand(-1, 3, -1, -1) - conv.mean) / conv.std for t in (prob, target))
    ]
    mse = torch.nn.functional.mse_loss
    torch.testing.assert_close(conv(prob, target), (mse(*c) + mse(*(x.relu() for x in c))) / 2)
    with pytest.raises(ValueError, match="unknown vgg16 layer 'relu9_9'"):
        PerceptualLoss(layers=["relu9_9"], pretrained=False)
    with pytest.raises(ValueError, match="network must be one of"):
        PerceptualLoss(network="resnet50", pretrained=False)


def test_perceptual_loss_alexnet_and_sum_reduction(batch):
    logits, target = batch
    prob = torch.sigmoid(logits)
    mean = PerceptualLoss(network="alexnet", pretrained=False)(prob, target)
    total = PerceptualLoss(network="alexnet", pretrained=False, reduction="sum")(prob, target)
    torch.testing.assert_close(total, mean * 5)


@pytest.mark.parametrize("name", ["mse", "mix"])
def test_configs_instantiate_with_global_pretrained_key(name):
    root = OmegaConf.create({"seed": 0, "pretrained": False, "loss": OmegaConf.load(CONF / f"{name}.yaml")})
    loss = instantiate(root.loss)
    assert isinstance(loss, {"mse": MSELoss, "mix": MixLoss}[name])
    if name == "mix":
        assert loss.weights_tag == "random" and loss.w_mse == 10.0 and loss.w_feat == 1.0
        assert loss.feat.layers == ("relu1_2", "relu2_2", "relu3_3", "relu4_3")


def test_mix_defaults_to_pretrained_and_reports_missing_file(tmp_path, monkeypatch):
    monkeypatch.setenv("TORCH_HOME", str(tmp_path))
    root = OmegaConf.create({"seed": 0, "loss": OmegaConf.load(CONF / "mix.yaml")})  # no global key
    with pytest.raises(
        InstantiationException, match=r"vgg16-397923af\.pth.*" + str(tmp_path / "hub" / "checkpoints")
    ) as err:
        instantiate(root.loss)
    assert isinstance(err.value.__cause__, MissingWeightsError)  # Hydra wraps it, the message survives


def test_mix_loads_vgg16_from_hub_cache(tmp_path, monkeypatch):
    ckpt = tmp_path / "hub" / "checkpoints"
    ckpt.mkdir(parents=True)
    saved = backbones.vgg16_features(False, seed=123)
    torch.save({f"features.{k}": v for k, v in saved.state_dict().items()}, ckpt / "vgg16-397923af.pth")
    monkeypatch.setenv("TORCH_HOME", str(tmp_path))
    loss = MixLoss(pretrained=True)
    assert loss.weights_tag == "imagenet"
    torch.testing.assert_close(loss.feat.net[21].weight, saved[21].weight)


def test_composed_config_gives_the_loss(compose):
    """Through the real Hydra composition (the global ``pretrained`` key forced off, as demo/tests do)."""
    mix_cfg = compose("loss=mix", "++pretrained=false")
    mse_cfg = compose("loss=mse")
    assert instantiate(mix_cfg.loss).weights_tag == "random"
    assert isinstance(instantiate(mse_cfg.loss), MSELoss)
