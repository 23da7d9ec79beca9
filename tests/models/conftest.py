from __future__ import annotations

import pytest
import torch

from sensemap_bench.models import build_model
from tests.helpers.models import MODEL_NAMES, model_cfg


@pytest.fixture(scope="session")
def models():
    """Each configured model, built once per session with a fixed seed."""
    out = {}
    for name in MODEL_NAMES:
        torch.manual_seed(0)
        out[name] = build_model(model_cfg(name))
    return out
