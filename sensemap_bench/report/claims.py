"""Claim by claim: does this store reproduce the paper?

Each claim of the paper becomes one :class:`Claim`: the paper's figure, ours, the rule that decides
it, and ``holds`` — ``True`` / ``False``, or ``None`` when it cannot be judged here (a missing run, a
metric computed with random backbones, latency not measured in this report run), always with the
reason. Where the judged quantity is a mean, the claim carries its sample or episode count and a 95 %
interval; ``conclusive`` says whether that interval lies entirely on one side of the rule's threshold
(a claim from too few samples is then reported, but flagged as not conclusive).

Intervals are normal approximations: a mean ± 1.96·s/√n, a difference of two means with the Welch
standard error (the test maps are the same for every model, so pairing would be tighter: ours is the
conservative one), a ratio of two means by the delta method.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field

import pandas as pd

from sensemap_bench.report import schema
from sensemap_bench.report.tables import TableResult

Z95 = 1.959964
#: Paper Table 5 (parameter counts): ours must lie within ±3 % of each.
PARAMS_TOLERANCE = 0.03
#: Abstract / Table 6: SenseMap explores 46.5 % faster than frontier; the claim we test is ≥ 40 %
#: at coverage ρ ≥ 0.85 and RA ≥ 0.85 (the abstract: coverage 88 %, RA 88 %).
TIME_REDUCTION_MIN = 0.40
COVERAGE_MIN = 0.85
RA_MIN = 0.85
#: Models of the "lightweight" claim (Table 5's four rows): model tag -> Table 5 row id.
LATENCY_MODELS = {"lama_fourier": "lama_fourier", "unet": "unet", "sensemapnet_large": "sensemapnet_large",
                  "sensemapnet": "sensemapnet"}
M_SSIM_STD = "test/ssim_std"
M_N_SAMPLES = "test/n_samples"
M_TIME_STD = "exploration_time_s_std"


@dataclass(frozen=True)
class Claim:
    """One paper claim judged against our runs: the rule applied, whether it holds (None: not judged) and
    why."""
    id: str
    statement: str
    paper: str
    ours: str
    rule: str
    holds: bool | None
    reason: str
    n: str = ""  # sample / episode counts the verdict rests on
    interval: tuple[float, float] | None = None  # 95 % interval of the judged quantity
    conclusive: bool | None = None  # the interval is entirely on one side of the threshold
    runs: tuple[str, ...] = ()

    def to_json(self) -> dict:
        """This claim as JSON-ready data (tuples become lists)."""
        out = asdict(self)
        out["interval"] = list(self.interval) if self.interval else None
        out["runs"] = list(self.runs)
        return out


@dataclass(frozen=True)
class Latency:
    """Single-map forward latency per model (ms), all measured in one process, interleaved."""

    ms: Mapping[str, float]
    size: int
    repeats: int
    how: str = ""


@dataclass
class _Lookup:
    tables: Mapping[str, TableResult]
    frame: pd.DataFrame
    run_metrics: dict[str, pd.Series] = field(default_factory=dict)

    def row(self, table: str, row: str):
        r = self.tables[table].row(row)
        return r if r.run is not None else None

    def metric(self, table: str, row: str, key: str) -> float | None:
        r = self.row(table, row)
        if r is None or self.frame.empty:
            return None
        match = self.frame[self.frame["run_id"] == r.run.run_id]
        if match.empty:
            return None
        value = match.iloc[0].get(f"metrics.{key}")
        try:
            value = float(value)
        except (TypeError, ValueError):
            return None
        return value if math.isfinite(value) else None

    def ours(self, table: str, row: str, col: str) -> float | None:
        r = self.row(table, row)
        return None if r is None else r.cells[col].ours

    def uncalibrated(self, table: str, row: str, col: str) -> bool:
        r = self.row(table, row)
        return bool(r and r.cells[col].uncalibrated)

    def run_id(self, table: str, row: str) -> str:
        r = self.row(table, row)
        return "" if r is None else r.run.run_id


# ---- statistics (pure) ---------------------------------------------------------------------------
def mean_interval(mean: float, sd: float | None, n: float | None) -> tuple[float, float] | None:
    """mean ± 1.96·sd/√n (``sd`` a sample standard deviation); None without sd or with n < 2."""
    if sd is None or n is None or n < 2:
        return None
    half = Z95 * sd / math.sqrt(n)
    return mean - half, mean + half


def diff_interval(m1: float, s1: float | None, n1: float | None, m2: float, s2: float | None,
                  n2: float | None) -> tuple[float, float] | None:
    """95 % interval of m1 − m2 (Welch standard error)."""
    if None in (s1, n1, s2, n2) or n1 < 2 or n2 < 2:
        return None
    half = Z95 * math.sqrt(s1**2 / n1 + s2**2 / n2)
    return m1 - m2 - half, m1 - m2 + half


def reduction_interval(m_new: float, s_new: float | None, n_new: float | None, m_base: float,
                       s_base: float | None, n_base: float | None) -> tuple[float, float] | None:
    """95 % interval of 1 − m_new/m_base (delta method on the ratio of two independent means)."""
    if None in (s_new, n_new, s_base, n_base) or n_new < 2 or n_base < 2 or m_new <= 0 or m_base <= 0:
        return None
    r = m_new / m_base
    se = r * math.sqrt(s_new**2 / (n_new * m_new**2) + s_base**2 / (n_base * m_base**2))
    return 1 - r - Z95 * se, 1 - r + Z95 * se


def sample_sd(population_sd: float | None, n: float | None) -> float | None:
    """The explore task logs population std (ddof 0); intervals need the sample one."""
    if population_sd is None or n is None or n < 2:
        return None
    return population_sd * math.sqrt(n / (n - 1))


def conclusive(interval: tuple[float, float] | None, threshold: float) -> bool | None:
    """Whether a 95% ``interval`` excludes ``threshold``; None without an interval."""
    if interval is None:
        return None
    return interval[0] > threshold or interval[1] < threshold


def _fmt(v: float | None, spec: str = ".3f") -> str:
    return "—" if v is None else format(v, spec)


def _ci_text(interval: tuple[float, float] | None, spec: str = ".3f") -> str:
    return "" if interval is None else f" (95% CI {format(interval[0], spec)} to {format(interval[1], spec)})"


def _verdict_reason(holds: bool, decisive: bool | None, n_text: str, what: str) -> str:
    if decisive is None:
        return f"{what}; no interval (no spread logged or fewer than 2 samples): {n_text}, not conclusive"
    if decisive:
        return f"{what}; the 95% interval excludes the threshold ({n_text})"
    return f"{what}; too few samples to be sure: the 95% interval includes the threshold ({n_text})"


# ---- the claims ----------------------------------------------------------------------------------
def params_claims(q: _Lookup) -> list[Claim]:
    """One claim per Table 5 model: our parameter count matches the paper's within the tolerance."""
    out = []
    for r in q.tables[schema.TABLE5.id].rows:
        cell = r.cells[schema.PARAMS.id]
        claim_id, label = f"params.{r.row.id}", r.row.label
        statement = f"{label} has the paper's parameter count (Table 5)"
        rule = f"|ours / paper − 1| ≤ {PARAMS_TOLERANCE:.0%}"
        paper = f"{_fmt(cell.paper, '.2f')} M"
        if r.run is None or cell.ours is None:
            out.append(Claim(claim_id, statement, paper, "—", rule, None, f"no usable run of {label}"))
            continue
        if cell.paper is None:
            out.append(Claim(claim_id, statement, "n/a", f"{cell.ours:.2f} M", rule, None,
                             "the paper's count is not available to us", runs=(r.run.run_id,)))
            continue
        dev = cell.ours / cell.paper - 1
        holds = abs(dev) <= PARAMS_TOLERANCE
        out.append(Claim(claim_id, statement, paper, f"{cell.ours:.2f} M ({dev:+.1%})", rule, holds,
                         f"deviation {dev:+.2%} (exact count, no sampling)", conclusive=True,
                         runs=(r.run.run_id,)))
    return out


def ssim_better(q: _Lookup, claim_id: str, statement: str, paper: str, a: tuple[str, str],
                b: tuple[str, str], extra: Callable[[], tuple[bool, str] | None] | None = None,
                strict: bool = True) -> Claim:
    """``a`` (table, row) beats (``strict``) or matches ``b``'s test SSIM; interval from both stds."""
    rule = f"SSIM({a[1]}) − SSIM({b[1]}) {'>' if strict else '≥'} 0"
    ma, mb = q.ours(*a, "ssim"), q.ours(*b, "ssim")
    runs = tuple(x for x in (q.run_id(*a), q.run_id(*b)) if x)
    missing = [row for (t, row), m in ((a, ma), (b, mb)) if m is None]
    if missing:
        return Claim(claim_id, statement, paper, "—", rule, None, f"no usable run of {', '.join(missing)}",
                     runs=runs)
    sa, sb = q.metric(*a, M_SSIM_STD), q.metric(*b, M_SSIM_STD)
    na, nb = q.metric(*a, M_N_SAMPLES), q.metric(*b, M_N_SAMPLES)
    ci = diff_interval(ma, sa, na, mb, sb, nb)
    holds = ma - mb > 0 if strict else ma - mb >= 0
    n_text = f"n = {_fmt(na, '.0f')} and {_fmt(nb, '.0f')} test maps"
    ours = f"{ma:.3f} vs {mb:.3f} (Δ {ma - mb:+.3f}{_ci_text(ci)})"
    reason = _verdict_reason(holds, conclusive(ci, 0.0), n_text, f"SSIM difference {ma - mb:+.4f}")
    if extra is not None:
        res = extra()
        if res is None:
            return Claim(claim_id, statement, paper, ours, rule + " and the parameter rule", None,
                         "no parameter count to judge the second part", n_text, ci, None, runs)
        ok, text = res
        holds, rule, ours = holds and ok, rule + " and " + text.split(":")[0], ours + "; " + text
    return Claim(claim_id, statement, paper, ours, rule, holds, reason, n_text, ci, conclusive(ci, 0.0), runs)


def third_of_params(q: _Lookup) -> tuple[bool, str] | None:
    """SenseMapNet has at most a third of the UNet's parameters: (holds, the figures as text), or None when a
    count is missing."""
    p_s = q.ours(schema.TABLE5.id, "sensemapnet", "params_m")
    p_u = q.ours(schema.TABLE5.id, "unet", "params_m")
    if p_s is None or p_u is None:
        return None
    limit = (1 + PARAMS_TOLERANCE) / 3
    return p_s / p_u <= limit, f"params ratio ≤ {limit:.3f}: ours {p_s:.2f} M / {p_u:.2f} M = {p_s / p_u:.3f}"


def fid_better(q: _Lookup) -> Claim:
    """The claim that SenseMapNet has a lower FID than LaMa-Fourier (Table 5)."""
    a, b = (schema.TABLE5.id, "sensemapnet"), (schema.TABLE5.id, "lama_fourier")
    statement = "SenseMapNet beats LaMa-Fourier on FID (Table 5)"
    rule = "FID(sensemapnet) < FID(lama_fourier)"
    paper = f"SenseMapNet FID {_fmt(q.tables[a[0]].row(a[1]).cells['fid'].paper, '.2f')} (abstract)"
    fa, fb = q.ours(*a, "fid"), q.ours(*b, "fid")
    runs = tuple(x for x in (q.run_id(*a), q.run_id(*b)) if x)
    if fa is None or fb is None:
        return Claim("table5.sensemapnet_beats_lama_fid", statement, paper, "—", rule, None,
                     "no usable run of " + ", ".join(r for (t, r), v in ((a, fa), (b, fb)) if v is None), runs=runs)
    ours = f"{fa:.2f} vs {fb:.2f}"
    if q.uncalibrated(*a, "fid") or q.uncalibrated(*b, "fid"):
        return Claim("table5.sensemapnet_beats_lama_fid", statement, paper, ours + " (uncalibrated)", rule, None,
                     "FID computed with a seeded random Inception (weights=random): not comparable, "
                     "not judged", runs=runs)
    n = q.metric(*a, M_N_SAMPLES)
    return Claim("table5.sensemapnet_beats_lama_fid", statement, paper, ours, rule, fa < fb,
                 f"FID difference {fa - fb:+.2f}; FID is a set statistic: no interval", f"n = {_fmt(n, '.0f')} test maps",
                 runs=runs)


def latency_claim(q: _Lookup, latency: Latency | None) -> Claim:
    """The 'lightweight' claim: SenseMapNet has the lowest inference latency of the models timed together in
    ``latency``."""
    statement = "SenseMapNet is the fastest of the four models at inference (the 'lightweight' claim)"
    rule = "latency(sensemapnet) is the lowest, all four measured in the same run"
    paper = "lightweight: 14.36 M parameters, the fewest of Table 5"
    if latency is None or not latency.ms:
        return Claim("lightweight.fastest_inference", statement, paper, "—", rule, None,
                     "latency not measured in this report run (the logged test/latency_ms come from "
                     "separate runs under different load)")
    missing = [m for m in LATENCY_MODELS if m not in latency.ms]
    ours = ", ".join(f"{m} {v:.2f} ms" for m, v in sorted(latency.ms.items(), key=lambda kv: kv[1]))
    if missing:
        return Claim("lightweight.fastest_inference", statement, paper, ours, rule, None,
                     f"no latency for {', '.join(missing)}")
    fastest = min(latency.ms, key=latency.ms.get)
    others = min(v for m, v in latency.ms.items() if m != "sensemapnet")
    return Claim("lightweight.fastest_inference", statement, paper, ours, rule, fastest == "sensemapnet",
                 f"fastest: {fastest}; SenseMapNet / next fastest = {latency.ms['sensemapnet'] / others:.2f} "
                 f"({latency.how})", f"{latency.repeats} interleaved repeats at {latency.size} px",
                 conclusive=abs(latency.ms["sensemapnet"] / others - 1) > 0.05)


def exploration_claims(q: _Lookup) -> list[Claim]:
    """Table 6 claims: the SenseMap explorers finish sooner than the frontier explorer, judged with 95%
    intervals."""
    t6 = schema.TABLE6.id
    values = {}
    for row in ("frontier", "sensemap", "sensemap_large"):
        m = q.ours(t6, row, "time_s")
        n = q.metric(t6, row, schema.M_EPISODES)
        values[row] = (m, sample_sd(q.metric(t6, row, M_TIME_STD), n), n,
                       q.ours(t6, row, "coverage"), q.ours(t6, row, "ra"))
    out = []
    statement = (f"SenseMap explores ≥ {TIME_REDUCTION_MIN:.0%} faster than frontier at coverage ≥ "
                 f"{COVERAGE_MIN} and RA ≥ {RA_MIN} (Table 6)")
    rule = f"1 − time(sensemap)/time(frontier) ≥ {TIME_REDUCTION_MIN}, coverage ≥ {COVERAGE_MIN}, RA ≥ {RA_MIN}"
    paper = "−46.5% (2335.56 s → 1248.68 s), coverage 0.88, RA 0.88"
    runs = tuple(x for x in (q.run_id(t6, "sensemap"), q.run_id(t6, "frontier")) if x)
    (mf, sf, nf, _, _), (ms, ss, ns, cov, ra) = values["frontier"], values["sensemap"]
    if mf is None or ms is None:
        out.append(Claim("table6.sensemap_faster", statement, paper, "—", rule, None,
                         "no usable run of " + ", ".join(r for r, v in values.items() if v[0] is None and
                                                          r != "sensemap_large"), runs=runs))
    else:
        red = 1 - ms / mf
        ci = reduction_interval(ms, ss, ns, mf, sf, nf)
        quality = cov is not None and ra is not None and cov >= COVERAGE_MIN and ra >= RA_MIN
        holds = red >= TIME_REDUCTION_MIN and quality
        n_text = f"{_fmt(ns, '.0f')} and {_fmt(nf, '.0f')} episodes"
        ours = (f"{-red:+.1%} ({mf:.1f} s → {ms:.1f} s{_ci_text(ci and (-ci[1], -ci[0]), '+.1%')}), "
                f"coverage {_fmt(cov)}, RA {_fmt(ra)}")
        why = f"time reduction {red:.1%}" + ("" if quality else f"; coverage/RA below {COVERAGE_MIN}")
        out.append(Claim("table6.sensemap_faster", statement, paper, ours, rule, holds,
                         _verdict_reason(holds, conclusive(ci, TIME_REDUCTION_MIN), n_text, why), n_text, ci,
                         conclusive(ci, TIME_REDUCTION_MIN), runs))
    statement = "SenseMapLarge explores at least as fast as SenseMap (Table 6)"
    rule = "time(sensemap_large) ≤ time(sensemap)"
    paper_large = "1166.50 s vs 1248.68 s"  # Table 6, rows SenseMapLarge and SenseMap (lines 434, 436)
    (ml, sl, nl, _, _) = values["sensemap_large"]
    runs = tuple(x for x in (q.run_id(t6, "sensemap_large"), q.run_id(t6, "sensemap")) if x)
    if ml is None or ms is None:
        out.append(Claim("table6.large_at_least_as_fast", statement, paper_large, "—", rule, None,
                         "no usable run of " + ", ".join(r for r in ("sensemap", "sensemap_large")
                                                         if values[r][0] is None), runs=runs))
    else:
        ci = diff_interval(ms, ss, ns, ml, sl, nl)  # time(sensemap) − time(large) ≥ 0
        holds = ml <= ms
        n_text = f"{_fmt(nl, '.0f')} and {_fmt(ns, '.0f')} episodes"
        out.append(Claim("table6.large_at_least_as_fast", statement, paper_large, f"{ml:.1f} s vs {ms:.1f} s"
                         f"{_ci_text(ci and (-ci[1], -ci[0]), '+.1f')}", rule, holds,
                         _verdict_reason(holds, conclusive(ci, 0.0), n_text, f"difference {ml - ms:+.1f} s"),
                         n_text, ci, conclusive(ci, 0.0), runs))
    return out


def judge(tables: Mapping[str, TableResult], frame: pd.DataFrame, latency: Latency | None = None) -> list[Claim]:
    """Every claim, in the order of the issue's list, from the report's tables and the run frame."""
    q = _Lookup(tables, frame)
    t4, t5 = schema.TABLE4.id, schema.TABLE5.id
    out = params_claims(q)
    for model, label in (("unet", "UNet"), ("sensemapnet", "SenseMapNet")):
        out.append(ssim_better(q, f"table4.hybrid_beats_mse.{model}",
                               f"{label}: the hybrid loss beats MSE on SSIM (Table 4)", "hybrid > MSE",
                               (t4, f"{model}/mix"), (t4, f"{model}/mse")))
    out.append(ssim_better(q, "table5.sensemapnet_vs_unet",
                           "SenseMapNet ≥ UNet on SSIM with a third of the parameters (Table 5)",
                           "SSIM ≥ UNet's; 14.36 M vs 43.57 M", (t5, "sensemapnet"), (t5, "unet"),
                           extra=lambda: third_of_params(q), strict=False))
    out.append(ssim_better(q, "table5.sensemapnet_beats_lama_ssim", "SenseMapNet beats LaMa-Fourier on SSIM "
                           "(Table 5)", "SenseMapNet SSIM 0.78 (abstract)", (t5, "sensemapnet"),
                           (t5, "lama_fourier")))
    out.append(fid_better(q))
    out.append(latency_claim(q, latency))
    out.extend(exploration_claims(q))
    return out


def summary(claims: list[Claim]) -> dict[str, int]:
    """Counts of claims that hold, fail and were not judged."""
    return {"holds": sum(c.holds is True for c in claims), "fails": sum(c.holds is False for c in claims),
            "not_judged": sum(c.holds is None for c in claims), "total": len(claims)}


@functools.lru_cache(maxsize=4)  # one measurement per report job, shared by its studies
def measure_latency(size: int, repeats: int = 7, warmup: int = 2, models=tuple(LATENCY_MODELS)) -> Latency:
    """Single-map forward latency of the four Table 5 models, built from ``conf/model`` with seeded
    weights (latency does not depend on the weights), interleaved A B C D per round so load from
    other processes hits all alike; the median per model, in ms."""
    import statistics
    import time

    import torch
    from omegaconf import OmegaConf

    from sensemap_bench.config import conf_dir
    from sensemap_bench.models import build_model
    from sensemap_bench.train.speed import free_cores

    threads = torch.get_num_threads()
    torch.set_num_threads(free_cores())  # two threads on busy shared cores spin on each other

    nets = {}
    for name in models:
        torch.manual_seed(0)
        nets[name] = build_model(OmegaConf.load(conf_dir() / "model" / f"{name}.yaml")).eval()
    x = torch.zeros(1, 3, size, size)
    x[:, 1] = 1.0  # all unknown: a valid one-hot input
    times: dict[str, list[float]] = {n: [] for n in nets}
    with torch.inference_mode():
        for n, net in nets.items():
            for _ in range(warmup):
                net(x)
        for _ in range(repeats):
            for n, net in nets.items():
                t0 = time.perf_counter()
                net(x)
                times[n].append((time.perf_counter() - t0) * 1e3)
    how = f"median of {repeats} interleaved fp32 eager forwards, {torch.get_num_threads()} threads"
    torch.set_num_threads(threads)
    return Latency({n: statistics.median(v) for n, v in times.items()}, size, repeats, how)
