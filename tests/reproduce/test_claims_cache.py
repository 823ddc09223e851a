"""The verdict code, the cache and the item statuses, on fake items and fake results
(no capability runs here)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mavcore.report import TableData
from mavcore.reproduce.claims import (
    CLAIMS,
    VERDICTS,
    AtLeast,
    AtMost,
    Claim,
    Near,
    Positive,
    Ratio,
    check_claims,
    key,
)
from mavcore.reproduce.items import ITEMS
from mavcore.reproduce.registry import Item, ItemContext, ItemOutput, select
from mavcore.reproduce.runner import reproduce, run_item

ISSUE_ARTEFACTS = (
    ["Fig 2.5"]
    + [f"Fig 2.{n}" for n in range(8, 13)]
    + [f"Fig 2.{n}" for n in range(16, 19)]
    + ["Table 3.1", "Table 3.2", "Table 3.3", "Table 3.5", "Table 3.6"]
    + ["Table 4.1", "Table 4.2", "Table 4.3"]
    + [f"Fig 4.{n}" for n in range(3, 8)]
)


def test_every_listed_table_and_figure_has_an_item():
    covered = {c for item in ITEMS for c in item.covers}
    assert [a for a in ISSUE_ARTEFACTS if a not in covered] == []
    assert any(c.startswith("Table 4.4") for c in covered)
    assert len({i.id for i in ITEMS}) == len(ITEMS)
    # every claim reads an item that exists
    assert {c.item for c in CLAIMS} <= {i.id for i in ITEMS}


def test_rules_at_their_boundaries():
    assert AtLeast(15.0).judge(60.0, 75.0) == "holds"
    assert AtLeast(15.0).judge(59.9, 75.0) == "partly"
    assert AtLeast(15.0).judge(0.0, 75.0) == "does not hold"
    assert Near(0.25, 0.5).judge(1.25, 1.0) == "holds"
    assert Near(0.25, 0.5).judge(0.6, 1.0) == "partly"
    assert Near(0.25, 0.5).judge(2.0, 1.0) == "does not hold"
    assert AtMost(1.0, 2.0).judge(0.075, 0.075) == "holds"
    assert AtMost(1.0, 2.0).judge(0.15, 0.075) == "partly"
    assert AtMost(1.0, 2.0).judge(0.151, 0.075) == "does not hold"
    assert Ratio(2.0, 4.0).judge(4.5, 9.0) == "holds"
    assert Ratio(2.0, 4.0).judge(36.1, 9.0) == "does not hold"
    assert Ratio(2.0, 4.0).judge(-1.0, 9.0) == "does not hold"
    assert Positive(0.05).judge(0.05, 0.0) == "holds"
    assert Positive(0.05).judge(0.01, 0.0) == "partly"
    assert Positive(0.05).judge(0.0, 0.0) == "does not hold"


def _law_values(pareto: float, sckf: float) -> dict[str, float]:
    laws = ("trapezoidal", "cubic", "quintic")
    return {f"{law}.{m}": v for law in laws for m, v in (("pareto", pareto), ("sckf", sckf))}


def test_a_violated_claim_does_not_hold():
    """Fake fusion results where the SC-KF beats Pareto: 'Pareto beats SC-KF by ~30 %'
    must not hold; the thesis' own numbers must hold."""
    claim = next(c for c in CLAIMS if c.id == "pareto_beats_sckf")
    bad = claim.check(_law_values(pareto=0.08, sckf=0.06), "regenerated")
    assert bad.verdict == "does not hold"
    assert bad.ours == pytest.approx(100 * (1 - 0.08 / 0.06))
    good = claim.check(_law_values(pareto=0.0538, sckf=0.0796), "regenerated")
    assert good.verdict == "holds"
    # the corridor claim on a fake run that never slows down
    speed = next(c for c in CLAIMS if c.id == "corridor_narrow_speed")
    fast = {"thesis.with_correction.mean_speed_narrow_mps": 2.44}
    assert speed.check(fast, "regenerated").verdict == "does not hold"


def test_claims_without_a_number():
    claim = next(c for c in CLAIMS if c.id == "depth_lowers_rpe")
    assert claim.check(None, "not built yet").verdict == "not built"
    assert claim.check(None, "no data").verdict == "no data"
    assert claim.check(None, "failed").verdict == "no result"
    assert claim.check({"rpe_reduction_pct": float("nan")}, "regenerated").verdict == "no result"
    results = {"slam_tables": ("failed", None)}
    checked = check_claims(results)
    assert {c.claim.item for c in checked} == {"slam_tables"}
    assert all(c.verdict in VERDICTS for c in checked)


def test_unknown_area_is_refused():
    with pytest.raises(ValueError, match="unknown area"):
        select(ITEMS, ["nope"])
    assert {i.area for i in select(ITEMS, ["fusion"])} == {"fusion"}


CALLS: list[dict] = []


def _fake(ctx: ItemContext) -> ItemOutput:
    CALLS.append(dict(ctx.params))
    print("a line for the log")
    ctx.advance(0.5, "half")
    (ctx.out / "fig.png").write_bytes(b"")
    value = ctx.params["value"]
    return ItemOutput(
        tables=[TableData("t", "fake", ["a"], [[str(value)]])],
        figures=["fig.png"],
        values={"x": value},
    )


def _broken(ctx: ItemContext) -> ItemOutput:
    raise RuntimeError("the capability broke")


def _items(value: float) -> list[Item]:
    return [
        Item("fake", "fake item", 2, "flow", ("Fig X",), _fake, {"value": value}, {"value": 2}),
        Item("unbuilt", "not built", 3, "slam", ("Table Y",), None, {}, {}),
        Item("nodata", "real", 3, "slam", ("real",), _fake, {"value": 1}, {}, data=("absent",)),
        Item("broken", "broken", 4, "fusion", ("Table Z",), _broken, {}, {}),
    ]


def test_statuses_and_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv("MAVCORE_CACHE", str(tmp_path / "cache"))
    CALLS.clear()
    out = tmp_path / "out"
    records = {
        r.item.id: r
        for r in reproduce(out, _items(1.0), quick=True, progress=False, data=tmp_path).records
    }
    assert {k: r.status for k, r in records.items()} == {
        "fake": "regenerated",
        "unbuilt": "not built yet",
        "nodata": "no data",
        "broken": "failed",
    }
    assert records["broken"].error == "RuntimeError: the capability broke"
    assert "the capability broke" in (out / "items" / "broken" / "log.txt").read_text()
    assert "a line for the log" in (out / "items" / "fake" / "log.txt").read_text()
    assert (out / "items" / "fake" / "t.md").is_file()
    for name in ("index.html", "report.md", "claims.yaml", "claims.md", "reproduction.json"):
        assert (out / name).is_file()
    # Same inputs: the result comes from the cache, the function is not called again.
    again = reproduce(out, _items(1.0), quick=True, progress=False, data=tmp_path)
    assert again.records[0].status == "cached" and len(CALLS) == 1
    assert again.records[0].output.values == {"x": 1.0}
    assert (out / "items" / "fake" / "fig.png").is_file()
    # Changed parameters: recomputed.
    third = run_item(_items(3.0)[0], True, out, tmp_path)
    assert third.status == "regenerated" and CALLS[-1] == {"value": 3.0}
    saved = json.loads((out / "items" / "fake" / "result.json").read_text())
    assert saved["output"]["values"] == {"x": 3.0}


def test_claim_of_an_unbuilt_item_is_not_built(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv("MAVCORE_CACHE", str(tmp_path / "cache"))
    claim = Claim("c", 3, "Table Y", "s", "unbuilt", 1.0, "m", AtMost(), key("x"))
    repro = reproduce(tmp_path / "out", _items(1.0)[1:2], progress=False, data=tmp_path)
    results = {r.item.id: (r.status, None) for r in repro.records}
    assert [c.verdict for c in check_claims(results, [claim])] == ["not built"]
