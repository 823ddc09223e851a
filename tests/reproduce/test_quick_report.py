"""``mavcore reproduce --quick`` end to end: one quick run (cached per item by input
hash, so a re-run on an unchanged tree only copies results), then its files, claims,
HTML and what a real headless browser renders of it."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from mavcore.paths import shared_data_dir
from mavcore.reproduce import CLAIMS, reproduce
from mavcore.reproduce.browser import find_browser, render
from mavcore.reproduce.claims import VERDICTS
from mavcore.reproduce.items import ITEMS

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("reproduce") / "quick"
    return reproduce(out, ITEMS, quick=True, progress=False, data=shared_data_dir(), jobs=2)


def test_every_item_regenerated_or_explained(quick):
    data = shared_data_dir()
    for record in quick.records:
        expected = {"regenerated", "cached"}
        if record.item.data and (data is None or not (data / record.item.data[0]).exists()):
            expected = {"no data"}
        assert record.status in expected, (record.item.id, record.status, record.error)
        if record.output is not None:
            assert record.output.tables, record.item.id
            for figure in record.output.figures:
                path = quick.out / "items" / record.item.id / figure
                assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    assert quick.seconds > 0 and quick.environment["mavcore"]


def test_files_and_claims(quick):
    out: Path = quick.out
    for name in ("index.html", "report.md", "claims.yaml", "claims.md", "reproduction.json"):
        assert (out / name).stat().st_size > 0, name
    claims = yaml.safe_load((out / "claims.yaml").read_text())
    assert [c["id"] for c in claims] == [c.id for c in CLAIMS]
    for c in claims:
        assert c["verdict"] in VERDICTS and c["rule"] and c["thesis"] is not None, c
        if c["verdict"] in ("holds", "partly", "does not hold"):
            assert c["ours"] is not None, c
    # claims.md: a header, a separator and one row per claim
    rows = [line for line in (out / "claims.md").read_text().splitlines() if line.startswith("|")]
    assert len(rows) == 2 + len(CLAIMS)


def test_html_is_valid_and_carries_the_thesis_numbers(quick):
    import html5lib

    text = (quick.out / "index.html").read_text()
    # strict: any WHATWG parse error (unclosed or misnested element, bad attribute) raises
    html5lib.HTMLParser(strict=True).parse(text)
    for thesis_number in ("0.095986", "0.0799", "0.614", "308.39"):  # Tables 3.1, 4.3, 3.5, 3.6
        assert thesis_number in text
    assert "http://" not in text and "https://" not in text  # nothing fetched
    assert str(quick.environment["git"]["commit"]) in text
    assert (quick.out / "report.md").read_text().startswith("# mavcore")


def test_rendered_in_a_headless_browser(quick):
    if find_browser() is None:
        pytest.fail("no chromium on PATH: scripts/install-system-deps.sh installs it")
    shot = quick.out / "screenshot.png"
    check = render(quick.out / "index.html", shot)
    figures = sum(len(r.output.figures) for r in quick.records if r.output is not None)
    assert check.images_total == figures > 0
    assert check.images_loaded == figures, check.images_missing
    assert check.claim_rows == len(quick.claims) == len(CLAIMS)
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The check can fail: the same page with one figure that does not exist.
    broken = quick.out / "broken.html"
    first = quick.records[0]
    src = f'src="items/{first.item.id}/{first.output.figures[0]}"'
    text = (quick.out / "index.html").read_text()
    assert src in text
    broken.write_text(text.replace(src, 'src="items/missing.png"', 1))
    bad = render(broken)
    broken.unlink()
    assert bad.images_missing == ["items/missing.png"]
    assert bad.images_loaded == figures - 1
