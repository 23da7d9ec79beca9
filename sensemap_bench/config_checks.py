"""Checks of the composed config, run once when a job starts: a bad value is one line naming the key.

Without them a mistyped override fails deep inside a task with someone else's words (``int()`` on
``trainer.max_epochs=abc``, torch on a zero batch size, a ``ZeroDivisionError`` for a zero resolution,
a derived key such as ``dataset.crop_size`` blamed for ``world.lidar.range_px=-5``). Each rule reads one
key; an absent key is not checked (foreign datasets and task configs carry only what they use).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException


class ConfigError(ValueError):
    """A config value out of its domain: ``<key>=<value>: expected <what>``."""


_ABSENT = object()
_MISSING = object()  # ``???``: a value the command must give (``task=evaluate run_id=...``)


@dataclass(frozen=True)
class Rule:
    """``key`` must satisfy ``test``; ``expected`` says what it must be. ``tasks``: only for these."""

    key: str
    expected: str
    test: Callable[[Any], bool]
    nullable: bool = False
    tasks: tuple[str, ...] | None = None


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return (_is_int(v) or isinstance(v, float)) and math.isfinite(float(v))


def int_at_least(key: str, low: int, **kw) -> Rule:
    """Rule: ``key`` must be an integer >= ``low``."""
    return Rule(key, f"an integer >= {low}", lambda v: _is_int(v) and v >= low, **kw)


def positive(key: str, **kw) -> Rule:
    """Rule: ``key`` must be a number > 0."""
    return Rule(key, "a number > 0", lambda v: _is_num(v) and v > 0, **kw)


def non_negative(key: str, **kw) -> Rule:
    """Rule: ``key`` must be a number >= 0."""
    return Rule(key, "a number >= 0", lambda v: _is_num(v) and v >= 0, **kw)


def fraction(key: str, low_open: bool, high_open: bool, **kw) -> Rule:
    """Rule: ``key`` must lie in [0, 1], each end open or closed as the flags say."""
    lo, hi = "(" if low_open else "[", ")" if high_open else "]"

    def ok(v: Any) -> bool:
        if not _is_num(v):
            return False
        return (v > 0 if low_open else v >= 0) and (v < 1 if high_open else v <= 1)

    return Rule(key, f"a number in {lo}0, 1{hi}", ok, **kw)


TRAINING = ("train", "evaluate")
SIMULATING = ("train", "build_dataset", "stats", "explore", "evaluate")

#: In dependency order: a key is checked before the keys derived from it (``world.crop_half_px``
#: follows ``world.lidar.range_px``), so the message names the value the user typed.
RULES: tuple[Rule, ...] = (
    Rule("seed", "an integer", _is_int),
    int_at_least("trainer.max_epochs", 1, tasks=TRAINING),
    int_at_least("datamodule.batch_size", 1, tasks=TRAINING),
    int_at_least("datamodule.num_workers", 0, tasks=TRAINING),
    int_at_least("trainer.accumulate_grad_batches", 1, tasks=TRAINING),
    int_at_least("callbacks.tracking.grid_every", 1, tasks=TRAINING),
    int_at_least("callbacks.tracking.grid_samples", 0, tasks=TRAINING),
    int_at_least("trainer.log_every_n_steps", 1, tasks=TRAINING),
    int_at_least("evaluation.test.latency_reps", 0, tasks=TRAINING),
    positive("world.meters_per_pixel", tasks=SIMULATING),
    int_at_least("world.pad_px", 0, tasks=SIMULATING),
    positive("world.robot.radius_m", tasks=SIMULATING),
    positive("world.robot.linear_speed_mps", tasks=SIMULATING),
    positive("world.robot.angular_speed_rps", tasks=SIMULATING),
    int_at_least("world.lidar.beams", 1, tasks=SIMULATING),
    positive("world.lidar.range_px", tasks=SIMULATING),
    non_negative("world.lidar.noise_std_px", tasks=SIMULATING),
    positive("world.crop_half_px", tasks=SIMULATING),
    int_at_least("dataset.samples", 1, tasks=SIMULATING),
    Rule(
        "dataset.crop_size",
        "null or a positive even integer (2L)",
        lambda v: _is_int(v) and v > 0 and v % 2 == 0,
        nullable=True,
        tasks=SIMULATING,
    ),
    int_at_least("dataset.sample_offset", 0, tasks=SIMULATING),
    int_at_least("dataset.sample_every_k", 1, tasks=SIMULATING),
    int_at_least("dataset.samples_per_episode", 1, tasks=SIMULATING),
    int_at_least("dataset.starts_per_map", 1, tasks=SIMULATING),
    fraction("dataset.train_ratio", low_open=True, high_open=False, tasks=SIMULATING),
    int_at_least("dataset.frame_px", 0, tasks=SIMULATING),
    int_at_least("dataset.workers", 0, tasks=SIMULATING),
    int_at_least("dataset.source.n_plans", 1, tasks=SIMULATING),
    fraction("datamodule.val_fraction", low_open=False, high_open=True, tasks=TRAINING),
    fraction("datamodule.gt_threshold", low_open=True, high_open=False, tasks=TRAINING),
    Rule(
        "datamodule.resize",
        "null or an integer >= 1",
        lambda v: _is_int(v) and v >= 1,
        nullable=True,
        tasks=TRAINING,
    ),
    int_at_least("task.maps", 1, tasks=("explore",)),
    int_at_least("task.starts", 1, tasks=("explore",)),
    int_at_least("task.workers", 0, tasks=("explore", "stats")),
    int_at_least("task.pngs", 0, tasks=("explore",)),
    Rule("run_id", "the id of a task=train run (run_id=<id>)", lambda v: isinstance(v, str) and bool(v.strip()),
         tasks=("evaluate",)),
)


def _value(cfg: DictConfig, key: str) -> Any:
    try:
        if OmegaConf.is_missing(cfg, key):
            return _MISSING
        return OmegaConf.select(cfg, key, default=_ABSENT, throw_on_missing=False)
    except Exception:  # noqa: BLE001 - another shape (e.g. a list of sources): not this rule's key
        return _ABSENT


def describe(value: Any) -> str:
    """The value as the user typed it: a typed schema (``world/schema``) turns ``0`` into ``0.0``."""
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return str(value)


def faults(cfg: DictConfig, rules: Iterable[Rule] = RULES) -> list[str]:
    """Every rule ``cfg`` breaks, as ``<key>=<value>: expected <what>`` lines (empty when all hold)."""
    task = str(OmegaConf.select(cfg, "task.name", default="") or "")
    out = []
    for rule in rules:
        if rule.tasks is not None and task not in rule.tasks:
            continue
        value = _value(cfg, rule.key)
        if value is _ABSENT or (value is None and rule.nullable):
            continue
        if value is _MISSING:
            out.append(f"{rule.key}=??? (not given): expected {rule.expected}")
        elif value is None or not rule.test(value):
            out.append(f"{rule.key}={describe(value)}: expected {rule.expected}")
    return out


def check_config(cfg: DictConfig) -> None:
    """Raise ``ConfigError`` for the first broken rule (the others follow in the same line)."""
    found = faults(cfg)
    if found:
        more = f" (and {len(found) - 1} more: {'; '.join(found[1:])})" if len(found) > 1 else ""
        raise ConfigError(found[0] + more)


def check_resolvable(cfg: DictConfig) -> None:
    """Raise ``ConfigError`` naming the key whose interpolation does not resolve (``seed='${nope}'``):
    the run's identity is the resolved config, so this is checked before any run opens."""
    try:
        OmegaConf.to_container(cfg, resolve=True)
    except OmegaConfBaseException as exc:
        key = str(exc.full_key or "?")
        reason = (str(exc.msg or exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ConfigError(f"{key}={describe(_raw_value(cfg, key))}: cannot be resolved ({reason})") from None


def _raw_value(cfg: DictConfig, key: str) -> Any:
    """The value of ``key`` as written (interpolations unresolved); ``?`` when it cannot be found."""
    data: Any = OmegaConf.to_container(cfg, resolve=False)
    try:
        for part in re.findall(r"[^.\[\]]+", key):
            data = data[int(part)] if isinstance(data, list) else data[part]
    except (KeyError, IndexError, TypeError, ValueError):
        return "?"
    return data
