"""The thesis' claims, each checked by code against our numbers.

A claim names the item whose result holds our value and how to get it from the item's
``values`` (a key, or a function of the values for a derived number), the thesis' value
and a rule. A rule turns (ours, thesis) into a verdict and says in words how it did:

- ``holds``: our number supports the claim within the rule's tolerance;
- ``partly``: same direction or order of magnitude, outside the tolerance;
- ``does not hold``: the opposite direction, or far outside;
- ``not built``: the item that would give our number is not built yet;
- ``no data``: the item needs real data that is absent;
- ``no result``: the item ran but failed or gave no number (the reason is in the item).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal, Union

from mavcore.reproduce import thesis

Verdict = Literal["holds", "partly", "does not hold", "not built", "no data", "no result"]
VERDICTS: tuple[Verdict, ...] = (
    "holds",
    "partly",
    "does not hold",
    "not built",
    "no data",
    "no result",
)


@dataclass(frozen=True)
class AtLeast:
    """A reduction or gain of about ``thesis`` (percent or a value where more is better):
    holds from ``thesis - tolerance`` up, partly while still positive (same direction),
    does not hold at zero or below."""

    tolerance: float

    def judge(self, ours: float, ref: float) -> Verdict:
        if ours >= ref - self.tolerance:
            return "holds"
        return "partly" if ours > 0 else "does not hold"

    def describe(self, ref: float) -> str:
        return (
            f"holds if ours >= {ref - self.tolerance:g} (thesis {ref:g} - {self.tolerance:g}); "
            "partly if ours > 0; does not hold otherwise"
        )


@dataclass(frozen=True)
class Near:
    """A value of about ``thesis``: holds within ``tolerance`` (absolute), partly within
    ``partly``, does not hold farther."""

    tolerance: float
    partly: float

    def judge(self, ours: float, ref: float) -> Verdict:
        gap = abs(ours - ref)
        if gap <= self.tolerance:
            return "holds"
        return "partly" if gap <= self.partly else "does not hold"

    def describe(self, ref: float) -> str:
        return (
            f"holds if |ours - {ref:g}| <= {self.tolerance:g}; partly if <= {self.partly:g}; "
            "does not hold otherwise"
        )


@dataclass(frozen=True)
class AtMost:
    """A time or error of at most about ``thesis``: holds up to ``factor`` times it,
    partly up to ``partly_factor`` times, does not hold above."""

    factor: float = 1.0
    partly_factor: float = 2.0

    def judge(self, ours: float, ref: float) -> Verdict:
        if ours <= self.factor * ref:
            return "holds"
        return "partly" if ours <= self.partly_factor * ref else "does not hold"

    def describe(self, ref: float) -> str:
        return (
            f"holds if ours <= {self.factor * ref:g} ({self.factor:g} x thesis); partly if "
            f"<= {self.partly_factor * ref:g} ({self.partly_factor:g} x); does not hold above"
        )


@dataclass(frozen=True)
class Ratio:
    """A ratio of about ``thesis`` (e.g. one method n times slower than another, which
    survives a change of machine): holds within a factor ``factor`` either way, partly
    within ``partly_factor``."""

    factor: float = 2.0
    partly_factor: float = 4.0

    def judge(self, ours: float, ref: float) -> Verdict:
        if ours <= 0:
            return "does not hold"
        spread = max(ours / ref, ref / ours)
        if spread <= self.factor:
            return "holds"
        return "partly" if spread <= self.partly_factor else "does not hold"

    def describe(self, ref: float) -> str:
        return (
            f"holds if ours is within x{self.factor:g} of {ref:g}; partly within "
            f"x{self.partly_factor:g}; does not hold otherwise"
        )


@dataclass(frozen=True)
class Positive:
    """A gain the thesis states without a number ("keeps a higher speed"): holds from
    ``margin`` up, partly while above zero, does not hold at zero or below. The thesis
    value of such a claim is 0 (no gain)."""

    margin: float

    def judge(self, ours: float, ref: float) -> Verdict:
        if ours >= ref + self.margin:
            return "holds"
        return "partly" if ours > ref else "does not hold"

    def describe(self, ref: float) -> str:
        return (
            f"the thesis gives no number: holds if ours >= {ref + self.margin:g}; partly if "
            f"ours > {ref:g}; does not hold otherwise"
        )


Rule = Union[AtLeast, Near, AtMost, Ratio, Positive]
Values = Mapping[str, Any]


@dataclass(frozen=True)
class Claim:
    """One claim: ``ours`` takes the item's values and returns our number (None when a
    value it needs is missing)."""

    id: str
    chapter: int
    source: str
    statement: str
    item: str
    thesis_value: float
    unit: str
    rule: Rule
    ours: Callable[[Values], float | None]

    def check(self, values: Values | None, item_status: str) -> ClaimResult:
        """The verdict for our ``values`` (None when the item has no result)."""
        rule_text = self.rule.describe(self.thesis_value)
        if item_status == "not built yet":
            return ClaimResult(self, None, "not built", rule_text)
        if item_status == "no data":
            return ClaimResult(self, None, "no data", rule_text)
        ours = None if values is None else _number(self.ours, values)
        if ours is None:
            return ClaimResult(self, None, "no result", rule_text)
        return ClaimResult(self, ours, self.rule.judge(ours, self.thesis_value), rule_text)


@dataclass(frozen=True)
class ClaimResult:
    claim: Claim
    ours: float | None
    verdict: Verdict
    rule: str

    def to_json(self) -> dict[str, Any]:
        c = self.claim
        return {
            "id": c.id,
            "chapter": c.chapter,
            "source": c.source,
            "statement": c.statement,
            "item": c.item,
            "thesis": c.thesis_value,
            "ours": self.ours,
            "unit": c.unit,
            "verdict": self.verdict,
            "rule": self.rule,
        }


def _number(fn: Callable[[Values], float | None], values: Values) -> float | None:
    try:
        v = fn(values)
    except (KeyError, TypeError, ZeroDivisionError):
        return None
    if v is None:
        return None
    v = float(v)
    return v if v == v else None  # nan is no result


def key(name: str) -> Callable[[Values], float | None]:
    """Our number is the item's value ``name``."""
    return lambda values: values[name]


def reduction(better: Callable[[Values], float], worse: Callable[[Values], float]):
    """Our number is the error reduction (percent) of ``better`` against ``worse``."""
    return lambda v: 100.0 * (1.0 - better(v) / worse(v))


def law_mean(method: str) -> Callable[[Values], float]:
    """The mean over the three time laws of a fusion method's average error norm."""
    return lambda v: sum(v[f"{law}.{method}"] for law in thesis.LAWS) / len(thesis.LAWS)


def _thesis_reduction(table: Mapping[str, tuple[float, ...]], better: str, worse: str) -> float:
    """The thesis' own reduction (percent), averaged over the time laws of its table."""
    pairs = zip(table[better], table[worse])
    gains = [100.0 * (1.0 - b / w) for b, w in pairs]
    return sum(gains) / len(gains)


def _mean_over(keys: list[str]) -> Callable[[Values], float]:
    return lambda v: sum(v[k] for k in keys) / len(keys)


CLAIMS: list[Claim] = [
    Claim(
        "corridor_narrow_speed",
        2,
        "Sec 2.3, Fig 2.9",
        "the cruise speed drops to about 1 m/s in the narrow part of the corridor",
        "corridor",
        thesis.NARROW_SPEED_MPS,
        "m/s",
        Near(0.25, 0.5),
        key("thesis.with_correction.mean_speed_narrow_mps"),
    ),
    Claim(
        "narrow_corridor_speed",
        2,
        "Sec 2.3, Fig 2.11",
        "in the narrow corridor too the speed drops to about 1 m/s",
        "corridor",
        thesis.NARROW_SPEED_MPS,
        "m/s",
        Near(0.25, 0.5),
        key("narrow.with_correction.mean_speed_narrow_mps"),
    ),
    Claim(
        "direction_correction_faster",
        2,
        "Sec 2.3, Fig 2.11",
        "the motion-direction correction keeps a higher speed in the narrow part than "
        "lateral control alone (gain, m/s; holds from 5 % of the ~1 m/s narrow speed)",
        "corridor",
        0.0,
        "m/s",
        Positive(0.05),
        lambda v: (
            v["narrow.with_correction.mean_speed_narrow_mps"]
            - v["narrow.without_correction.mean_speed_narrow_mps"]
        ),
    ),
    Claim(
        "depth_lowers_rpe",
        3,
        "Table 3.1",
        "depth lowers the RPE against RGB only by about 75 %",
        "slam_tables",
        thesis.TABLE_3_1_IMPROVEMENT_PCT,
        "%",
        AtLeast(15.0),
        key("rpe_reduction_pct"),
    ),
    Claim(
        "every_frame_scale_lowers_ate",
        3,
        "Table 3.2",
        "estimating the scale at every frame lowers the ATE against the first frame only "
        "by about 30 %",
        "slam_tables",
        thesis.TABLE_3_2_IMPROVEMENT_PCT,
        "%",
        AtLeast(10.0),
        key("ate_reduction_pct"),
    ),
    Claim(
        "ate_magnitude",
        3,
        "Table 3.2",
        "RGB+Depth ATE of a few centimetres (thesis mean over its 7 sequences)",
        "slam_tables",
        sum(v[1] for v in thesis.TABLE_3_2.values()) / len(thesis.TABLE_3_2),
        "m",
        AtMost(1.0, 2.0),
        key("ate_every_frame_mean_m"),
    ),
    Claim(
        "cooperative_continuous_depth",
        3,
        "Table 3.3",
        "with two vehicles, continuous depth lowers the ATE against depth at the first "
        "frame by about 20 %",
        "cooperative",
        thesis.TABLE_3_3_IMPROVEMENT_PCT,
        "%",
        AtLeast(10.0),
        key("ate_reduction_pct"),
    ),
    Claim(
        "cooperative_ate",
        3,
        "Table 3.3",
        "average ATE of both vehicles about 0.07 m",
        "cooperative",
        thesis.TABLE_3_3_AVERAGE_ATE_M,
        "m",
        AtMost(1.0, 2.0),
        key("ate_continuous_mean_m"),
    ),
    Claim(
        "real_kinect_ate",
        3,
        "Table 3.2 (real data)",
        "on a real hand-held Kinect sequence (7-Scenes), ATE of the magnitude of Table 3.2",
        "slam_7scenes",
        sum(v[1] for v in thesis.TABLE_3_2.values()) / len(thesis.TABLE_3_2),
        "m",
        AtMost(1.0, 2.0),
        key("ate_rmse_m"),
    ),
    Claim(
        "room_planning_time_test1",
        3,
        "Table 3.5",
        "planning time T_p of Test 1 (mean, s)",
        "table3_5",
        0.075,
        "s",
        AtMost(1.0, 2.0),
        key("test1.T_p_mean"),
    ),
    Claim(
        "room_replanning_time_test1",
        3,
        "Table 3.5",
        "replanning time T_r of Test 1 (mean, s)",
        "table3_5",
        0.614,
        "s",
        AtMost(1.0, 2.0),
        key("test1.T_r_mean"),
    ),
    Claim(
        "room_planning_time_test2",
        3,
        "Table 3.5",
        "planning time T_p of Test 2 (mean, s)",
        "table3_5",
        0.017,
        "s",
        AtMost(1.0, 2.0),
        key("test2.T_p_mean"),
    ),
    Claim(
        "room_replanning_time_test2",
        3,
        "Table 3.5",
        "replanning time T_r of Test 2 (mean, s)",
        "table3_5",
        0.067,
        "s",
        AtMost(1.0, 2.0),
        key("test2.T_r_mean"),
    ),
    Claim(
        "wide_planning_time",
        3,
        "Table 3.6",
        "planning time T_p in the 100 m world, low complexity (mean of LL and LH, s)",
        "table3_6",
        (0.21 + 0.39) / 2,
        "s",
        AtMost(1.0, 2.0),
        _mean_over(["LL.T_p_mean", "LH.T_p_mean"]),
    ),
    Claim(
        "wide_replanning_time",
        3,
        "Table 3.6",
        "replanning time T_r in the 100 m world, low complexity (mean of LL and LH, s)",
        "table3_6",
        (0.12 + 0.07) / 2,
        "s",
        AtMost(1.0, 2.0),
        _mean_over(["LL.T_r_mean", "LH.T_r_mean"]),
    ),
    Claim(
        "short_visibility_more_replans",
        3,
        "Table 3.6",
        "short visibility causes more replanning episodes: N_r(LL) - N_r(LH)",
        "table3_6",
        0.9 - 0.3,
        "replans",
        AtLeast(0.3),
        lambda v: v["LL.N_r_mean"] - v["LH.N_r_mean"],
    ),
    Claim(
        "pareto_beats_vision_sync",
        4,
        "Table 4.1",
        "Pareto fusion lowers the vision-only error norm (synchronous, mean over the laws, %)",
        "fusion_sync",
        _thesis_reduction(thesis.TABLE_4_1, "pareto", "vision"),
        "%",
        AtLeast(5.0),
        reduction(law_mean("pareto"), law_mean("vision")),
    ),
    Claim(
        "pareto_beats_vision_async",
        4,
        "Table 4.2",
        "Pareto fusion lowers the vision-only error norm (asynchronous, mean over the laws, %)",
        "fusion_async",
        _thesis_reduction(thesis.TABLE_4_2, "pareto", "vision"),
        "%",
        AtLeast(10.0),
        reduction(law_mean("pareto"), law_mean("vision")),
    ),
    Claim(
        "pareto_beats_sckf",
        4,
        "Table 4.3",
        "Pareto fusion beats the SC-KF by about 30 % (asynchronous, mean over the laws)",
        "fusion_async",
        thesis.TABLE_4_3_IMPROVEMENT_PCT,
        "%",
        AtLeast(10.0),
        reduction(law_mean("pareto"), law_mean("sckf")),
    ),
    Claim(
        "pareto_step_time",
        4,
        "Table 4.4",
        "Pareto step time 1.6 ms (Intel Core i7)",
        "fusion_async",
        thesis.TABLE_4_4["pareto"][1],
        "ms",
        AtMost(1.0, 2.0),
        key("ms.pareto_grid"),
    ),
    Claim(
        "sckf_step_time",
        4,
        "Table 4.4",
        "SC-KF step time 0.18 ms (Intel Core i7)",
        "fusion_async",
        thesis.TABLE_4_4["sckf"][1],
        "ms",
        AtMost(1.0, 2.0),
        key("ms.sckf"),
    ),
    Claim(
        "pareto_sckf_time_ratio",
        4,
        "Table 4.4",
        "Pareto is about 9 times slower than the SC-KF (1.6 ms / 0.18 ms)",
        "fusion_async",
        thesis.TABLE_4_4["pareto"][1] / thesis.TABLE_4_4["sckf"][1],
        "x",
        Ratio(2.0, 4.0),
        lambda v: v["ms.pareto_grid"] / v["ms.sckf"],
    ),
]


def check_claims(
    results: Mapping[str, tuple[str, Values | None]], claims: list[Claim] | None = None
) -> list[ClaimResult]:
    """Every claim against ``results``: item id -> (status, values). A claim whose item
    is absent from ``results`` (not selected by ``--only``) is left out."""
    out = []
    for claim in CLAIMS if claims is None else claims:
        if claim.item in results:
            status, values = results[claim.item]
            out.append(claim.check(values, status))
    return out
