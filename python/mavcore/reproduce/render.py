"""The reports of a reproduction: ``claims.yaml``, ``claims.md``, ``report.md`` and
``index.html`` (one static page: no script from elsewhere, figures as relative files,
sections per chapter, the thesis' tables beside ours, machine / versions / commit)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml

from mavcore.report import TableData, format_value
from mavcore.reproduce.registry import CHAPTERS

TEMPLATES = Path(__file__).resolve().parent / "templates"

#: Verdict -> CSS class of its cell.
VERDICT_CLASS = {
    "holds": "holds",
    "partly": "partly",
    "does not hold": "fails",
    "not built": "missing",
    "no data": "missing",
    "no result": "fails",
}


def claims_table(claims: list[dict[str, Any]]) -> TableData:
    """The claims as one table (claims.md, report.md)."""
    rows = [
        [
            c["source"],
            c["statement"],
            f"{format_value(c['thesis'], '.4g')} {c['unit']}",
            "-" if c["ours"] is None else f"{format_value(c['ours'], '.4g')} {c['unit']}",
            c["verdict"],
            c["rule"],
        ]
        for c in claims
    ]
    header = ["source", "claim", "thesis", "ours", "verdict", "rule"]
    return TableData("claims", "Thesis claims checked by code", header, rows)


def _table(data: dict[str, Any]) -> TableData:
    return TableData(data["name"], data["title"], data["header"], data["rows"])


def _summary(claims: list[dict[str, Any]]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for c in claims:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
    return counts


def _status_line(item: dict[str, Any]) -> str:
    status = item["status"]
    if status == "failed":
        return f"failed: {item['error']}"
    if status == "cached":
        return f"regenerated earlier, same inputs (cached; computed in {item['compute_seconds']} s)"
    if status == "regenerated":
        return f"regenerated in {item['seconds']} s"
    return status


def report_markdown(data: dict[str, Any]) -> str:
    """report.md: the same content as index.html, figures as relative links."""
    env = data["environment"]
    git = env["git"]
    lines = [
        "# mavcore: reproduction of the thesis' tables and figures",
        "",
        f"Mode **{data['mode']}**, {data['seconds']} s wall ({data['jobs']} job(s), "
        f"{data['cpu_seconds']} CPU-s) on {env['host']} "
        f"({env['cpu']}, {env['cpus']} CPUs, load {env['load_average_1_5_15']}), "
        f"{env['date_utc']} UTC; mavcore {env['mavcore']}, commit {git['commit']}"
        + (" (uncommitted changes)" if git["dirty"] else ""),
        "",
        "## Claims",
        "",
        claims_table(data["claims"]).markdown(title=False),
        "## Items",
        "",
    ]
    items = TableData(
        "items",
        "",
        ["item", "chapter", "covers", "status"],
        [
            [i["id"], str(i["chapter"]), ", ".join(i["covers"]), _status_line(i)]
            for i in data["items"]
        ],
    )
    lines.append(items.markdown(title=False))
    for chapter, title in CHAPTERS.items():
        chapter_items = [i for i in data["items"] if i["chapter"] == chapter]
        if not chapter_items:
            continue
        lines += [f"## {title}", ""]
        for item in chapter_items:
            lines += [f"### {item['title']} ({', '.join(item['covers'])})", ""]
            lines += [f"Status: {_status_line(item)}.", ""]
            for t in item["thesis_tables"]:
                lines.append(_table(t).markdown())
            out = item["output"]
            if out is None:
                continue
            for t in out["tables"]:
                lines.append(_table(t).markdown())
            for f in out["figures"]:
                lines += [f"![{f}](items/{item['id']}/{f})", ""]
            lines += [f"- {n}" for n in out["notes"]] + [""]
    lines += ["## Environment", "", "```", yaml.safe_dump(env, sort_keys=False), "```", ""]
    return "\n".join(lines)


def report_html(data: dict[str, Any]) -> str:
    """index.html from ``templates/index.html.j2``."""
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        autoescape=jinja2.select_autoescape(["html", "j2"]),
        undefined=jinja2.StrictUndefined,
    )
    chapters = [
        (title, [i for i in data["items"] if i["chapter"] == chapter])
        for chapter, title in CHAPTERS.items()
    ]
    return env.get_template("index.html.j2").render(
        data=data,
        chapters=[(t, items) for t, items in chapters if items],
        summary=_summary(data["claims"]),
        verdict_class=VERDICT_CLASS,
        status_line=_status_line,
        fmt=lambda v: format_value(v, ".4g"),
        environment_yaml=yaml.safe_dump(data["environment"], sort_keys=False),
    )


def write_reports(out: Path, data: dict[str, Any]) -> dict[str, Path]:
    """reproduction.json, claims.yaml, claims.md, report.md and index.html in ``out``
    from a reproduction's JSON (:meth:`mavcore.reproduce.runner.Reproduction.to_json`)."""
    paths = {
        "json": out / "reproduction.json",
        "claims_yaml": out / "claims.yaml",
        "claims_md": out / "claims.md",
        "markdown": out / "report.md",
        "html": out / "index.html",
    }
    paths["json"].write_text(json.dumps(data, indent=1, default=str))
    paths["claims_yaml"].write_text(yaml.safe_dump(data["claims"], sort_keys=False))
    paths["claims_md"].write_text(claims_table(data["claims"]).markdown())
    paths["markdown"].write_text(report_markdown(data))
    paths["html"].write_text(report_html(data))
    return paths
