from __future__ import annotations

import pytest
import torch

from sensemap_bench.models import build_model
from tests.helpers.models import MODEL_NAMES, NARROW_MODELS, model_cfg


@pytest.fixture(scope="session")
def models():
    """Each model with its configured graph and few channels (``NARROW_MODELS``), real seeded
    weights, built once per session: for what a model computes (outputs, gradients, folding, export)."""
    out = {}
    for name in MODEL_NAMES:
        torch.manual_seed(0)
        out[name] = build_model(model_cfg(name, NARROW_MODELS[name]))
    return out


@pytest.fixture(scope="session")
def configured():
    """Each configured model on the meta device (shapes only, no weights): for its widths and counts."""
    with torch.device("meta"):
        return {name: build_model(model_cfg(name)) for name in MODEL_NAMES}
