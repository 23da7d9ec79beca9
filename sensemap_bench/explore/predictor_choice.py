"""Which trained model the SenseMap explorer of ``task=explore`` plans with: ``explorer.predictor``'s
run id or checkpoint, else the newest finished training run of the model with the explore run's
scale, loss and input size. A model that does not fit is an error naming it, never resized.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from sensemap_bench.report.schema import (
    TAG_PREDICTOR_CHECKPOINT,
    TAG_PREDICTOR_INPUT_PX,
    TAG_PREDICTOR_LOSS,
    TAG_PREDICTOR_ORACLE,
    TAG_PREDICTOR_RUN,
)

#: The lookup's default loss: Table 6 explores with the models of the scale comparison, which are
#: trained with the hybrid loss (paper Sec. 5.3, source line 378; Table 5).
DEFAULT_PREDICTOR_LOSS = "mix"
#: How many of the newest finished training runs of the model the lookup examines.
LOOKUP_DEPTH = 500


@dataclass(frozen=True)
class PredictorChoice:
    """Where the explorer's model comes from (``source``: ``load_predictor`` keywords, or the oracle)
    and the explore-run tags that say which model it is (run id or file, loss, input size)."""

    source: dict[str, Any]
    tags: dict[str, str]


def _px_from_params(params: dict[str, str]) -> str | None:
    """Input side of a training run logged before the ``input_px`` tag: its config's resize (where
    the config of its day kept it), crop size or 2·crop_half_px, read from the flattened-config params."""
    for key, factor in (("datamodule.resize", 1), ("dataset.loader.resize", 1), ("dataset.crop_size", 1),
                        ("world.crop_half_px", 2)):
        value = params.get(key)
        if value not in (None, "", "None", "null"):
            return str(factor * int(float(value)))
    return None


def train_run_facts(run) -> dict[str, str | None]:
    """Model, scale, loss and input side (px) of an MLflow training run, from its tags (params for
    the input side of older runs)."""
    tags = run.data.tags
    return {"model": tags.get("model"), "scale": tags.get("scale"), "loss": tags.get("loss"),
            "input_px": tags.get("input_px") or _px_from_params(run.data.params)}


def checkpoint_facts(path: Path) -> dict[str, str | None]:
    """Model, loss and input side recorded in a checkpoint's ``hyper_parameters`` (its scale is not)."""
    from sensemap_bench.explore.predictor import checkpoint_description

    desc = checkpoint_description(path)
    model = desc.get("model_cfg") or {}
    return {"model": model.get("name"), "loss": desc.get("loss"),
            "input_px": str(desc["input_px"]) if desc.get("input_px") else None}


def fit_problems(found: dict[str, str | None], want: dict[str, str | None]) -> list[str]:
    """Why a model does not fit: every wanted property (``None`` = any) that it has otherwise."""
    return [f"{key} {found.get(key) or 'not recorded'}, expected {value}"
            for key, value in want.items() if value is not None and found.get(key) != value]


def _describe(facts: dict[str, str | None]) -> str:
    return ", ".join(f"{k} {v}" for k, v in facts.items() if v is not None) or "nothing recorded"


def resolve_predictor_source(explorer_cfg: DictConfig, tracking_uri: str, scale: str | None = None,
                             input_px: int | None = None) -> PredictorChoice:
    """The explorer's model: ``run_id`` or ``checkpoint`` when given, else the newest FINISHED training
    run of ``model_name`` with the explore run's scale (``predictor.scale`` overrides), loss
    ``predictor.loss`` (default ``mix``) and input side ``input_px`` (what this config's dataset trains
    at). A model of another scale, loss or size is never used: the error names the run (or file)
    found and why it does not fit. A file is checked for what it records (model, loss, input side)."""
    p = explorer_cfg.predictor
    if p.get("oracle"):
        return PredictorChoice({"oracle": True}, {TAG_PREDICTOR_ORACLE: "True"})
    model = str(p.model_name)
    want = {"model": model, "scale": str(p.scale) if p.get("scale") else scale,
            "loss": str(p.get("loss") or DEFAULT_PREDICTOR_LOSS),
            "input_px": str(int(input_px)) if input_px else None}
    hint = "set explorer.predictor.scale / .loss, or train one at this size"
    if p.get("checkpoint"):
        path = Path(str(p.checkpoint))
        if not path.is_file():
            raise FileNotFoundError(f"explorer.predictor.checkpoint: {path} is not a file (expected a Lightning "
                                    "checkpoint of a training run, e.g. outputs/checkpoints/<run>/best.ckpt)")
        facts = checkpoint_facts(path)
        wanted = {k: v for k, v in want.items() if k != "scale" and (k == "input_px" or facts.get(k))}
        problems = fit_problems(facts, wanted)
        if problems:
            raise ValueError(f"explorer.predictor.checkpoint={path} ({_describe(facts)}) does not fit this explore "
                             f"run: {'; '.join(problems)} ({hint})")
        return PredictorChoice({"checkpoint": str(path)}, {
            TAG_PREDICTOR_CHECKPOINT: str(path), "predictor_model": facts["model"] or model,
            TAG_PREDICTOR_LOSS: facts["loss"] or "not recorded", TAG_PREDICTOR_INPUT_PX: facts["input_px"] or "?"})
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=tracking_uri)
    if p.get("run_id"):
        check_predictor_run(str(p.run_id), tracking_uri)
        run = client.get_run(str(p.run_id))
        facts = train_run_facts(run)
        problems = fit_problems(facts, want)
        if problems:
            raise ValueError(f"explorer.predictor.run_id={p.run_id}: run {p.run_id} ({_describe(facts)}) does not fit "
                             f"this explore run: {'; '.join(problems)} ({hint})")
        runs = [run]
    else:
        exps = [e.experiment_id for e in client.search_experiments()]
        flt = f"tags.task = 'train' and tags.model = '{model}' and attributes.status = 'FINISHED'"
        found = client.search_runs(exps, filter_string=flt, order_by=["attributes.start_time DESC"],
                                   max_results=LOOKUP_DEPTH)
        if not found:
            raise ValueError(f"explorer.predictor: no finished train run of model {model!r} in {tracking_uri}; "
                             "train one or set predictor.run_id / .checkpoint")
        runs = [r for r in found if not fit_problems(train_run_facts(r), want)]
        if not runs:
            newest = found[0]
            facts = train_run_facts(newest)
            raise ValueError(
                f"explorer.predictor: no finished train run of model {model!r} fits this explore run "
                f"({_describe({k: v for k, v in want.items() if k != 'model'})}); newest found: run "
                f"{newest.info.run_id} ({_describe(facts)}): {'; '.join(fit_problems(facts, want))}; train one "
                f"(task=train experiment={want['scale']} model={model} loss={want['loss']}) or set "
                "predictor.run_id / .checkpoint")
    chosen = runs[0]
    facts = train_run_facts(chosen)
    return PredictorChoice({"run_id": chosen.info.run_id}, {
        TAG_PREDICTOR_RUN: chosen.info.run_id, "predictor_model": facts["model"] or model,
        "predictor_scale": facts["scale"] or "?", TAG_PREDICTOR_LOSS: facts["loss"] or "?",
        TAG_PREDICTOR_INPUT_PX: facts["input_px"] or "?"})


def check_predictor_run(run_id: str, tracking_uri: str) -> None:
    """``explorer.predictor.run_id`` names a training run of this store (checked before any episode)."""
    from mlflow.tracking import MlflowClient

    from sensemap_bench.tracking.store import first_line, redact

    try:
        run = MlflowClient(tracking_uri=tracking_uri).get_run(run_id)
    except Exception as exc:  # noqa: BLE001 - MLflow's own exception: one line naming key and store
        raise ValueError(f"explorer.predictor.run_id={run_id!r}: no such MLflow run in {redact(tracking_uri)} "
                         f"({first_line(exc)})") from None
    task = run.data.tags.get("task")
    if task != "train":
        raise ValueError(f"explorer.predictor.run_id={run_id!r}: run is a {task or 'untagged'} run, "
                         "not a training run (tags.task != 'train')")
