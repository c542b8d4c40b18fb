"""``skyscan leaderboard RESULTS_DIR --out leaderboards/SUITE``: a suite's results as a report.

Writes, from the ``metrics.json`` and ``job.json`` of every run of a ``skyscan bench`` folder:

- ``results.json``: per task, the columns in the suite's fixed order and one row per method (mean,
  95 % interval, number of runs, direction, unit), ranked;
- ``README.md``: the ranked tables with direction markers (↑ higher is better, ↓ lower) and
  mean ± interval, failed methods with their error, and the run metadata;
- ``index.html``: one static page (no server, no external script): sortable tables, ROC curves,
  tracking plots and timing bars, drawn from the same data;
- ``meta.json``: hardware, versions, dataset hashes, dates.

The interval is a Student-t 95 % interval of the mean over a method's runs (shuffles or seeds);
with a single run it is the metric's own interval where it declares one (a bootstrap), else none.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from scipy import stats

from skyscan.config import from_dict, read_yaml
from skyscan.errors import SkyscanError
from skyscan.format.atomic import write_text
from skyscan.version import __version__

from .jobs import JOB_FILE, REDO_HINT, SUITE_RECORD_HINT
from .plain import plain, read_json
from .suites import Suite, TaskSpec

ARROW = {"higher": "↑", "lower": "↓"}


class LeaderboardError(SkyscanError):
    """A results folder is not the output of ``skyscan bench``."""


@dataclass(frozen=True)
class Cell:
    mean: float | None
    interval: float | None
    n: int
    direction: str | None
    unit: str | None


def summarize(values: list[float], own_interval: list | None) -> tuple[float | None, float | None]:
    """Mean and 95 % half-width over runs (see the module docstring)."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=np.float64)
    if v.size == 0:
        return None, None
    mean = float(v.mean())
    if v.size >= 2:
        half = float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
        return mean, half
    if own_interval and all(x is not None for x in own_interval):
        lo, hi = own_interval
        return mean, float((hi - lo) / 2)
    return mean, None


def _lookup(metrics: dict, column: str) -> dict | None:
    section, name = column.split(".", 1)
    entry = (metrics.get(section) or {}).get(name)
    return entry if isinstance(entry, dict) and "value" in entry else None


def _check_columns(task: TaskSpec, metrics: list[dict], suite_file: Path) -> None:
    """:class:`LeaderboardError` for a column that no run has although its section was scored in
    some run: a misspelt metric, which would otherwise be a column of dashes. (A section scored in
    no run, as tracking for detectors only, leaves its columns empty, as it should.)"""
    for col in task.columns:
        section = col.split(".", 1)[0]
        scored = [m[section] for m in metrics if isinstance(m.get(section), dict)
                  and any(_lookup(m, f"{section}.{k}") for k in m[section])]
        if scored and not any(_lookup(m, col) for m in metrics):
            have = sorted({k for sec in scored for k, v in sec.items() if isinstance(v, dict) and "value" in v})
            raise LeaderboardError(f"{suite_file}: task {task.name}: column {col!r} is in no run's "
                                   f"metrics.json; its {section} metrics are {', '.join(have)}")


def _metrics(path: Path) -> dict:
    """A run's metrics.json, with the metadata the report needs; one clear error if damaged."""
    m = read_json(path, LeaderboardError, REDO_HINT)
    try:
        meta = m["meta"]
        _ = [meta["dataset"][k] for k in ("name", "dataset_version", "preset", "seed", "sha256")]
        _ = meta["run"]["finished"]
    except (KeyError, TypeError) as e:
        raise LeaderboardError(f"{path}: damaged, its meta lacks {e}; {REDO_HINT}") from None
    return m


def collect(results_dir: Path) -> dict:
    """Everything the report shows, as plain data (this is ``results.json`` plus curves)."""
    results_dir = Path(results_dir)
    suite_file, record_file = results_dir / "suite.yaml", results_dir / "suite.json"
    if not suite_file.is_file() or not record_file.is_file():
        raise LeaderboardError(f"{results_dir}: no suite.yaml/suite.json; not a 'skyscan bench' results "
                               "folder")
    suite = from_dict(Suite, read_yaml(suite_file), source=str(suite_file))
    record = read_json(record_file, LeaderboardError, SUITE_RECORD_HINT)
    tasks, curves, datasets, hosts, dates, loads, commits = [], {}, {}, {}, [], [], set()
    for task in suite.tasks:
        rows, task_metrics = [], []
        task_dir = results_dir / "runs" / task.name
        for mdir in sorted(p for p in task_dir.iterdir() if p.is_dir()) if task_dir.is_dir() else []:
            runs = sorted(p for p in mdir.iterdir() if (p / JOB_FILE).is_file())
            if not runs:
                continue
            jobs = [read_json(p / JOB_FILE, LeaderboardError, REDO_HINT) for p in runs]
            done = [p for p, j in zip(runs, jobs) if j.get("status") == "done"]
            metrics = [_metrics(p / "metrics.json") for p in done]
            errors = sorted({str(j.get("error", f"status {j.get('status')!r}")) for j in jobs
                             if j.get("status") != "done"})
            task_metrics += metrics
            cells = {}
            for col in task.columns:
                entries = [_lookup(m, col) for m in metrics]
                present = [e for e in entries if e is not None]
                mean, half = summarize([e["value"] for e in present],
                                       present[0].get("interval") if len(present) == 1 else None)
                cells[col] = Cell(mean, half, len([e for e in present if e["value"] is not None]),
                                  present[0]["direction"] if present else None,
                                  present[0]["unit"] if present else None)
            first = metrics[0]["meta"] if metrics else {}
            for m in metrics:
                d = m["meta"]["dataset"]
                datasets[d["sha256"]] = {k: d[k] for k in ("name", "dataset_version", "preset", "seed",
                                                           "sha256")}
                hosts[json.dumps(m["meta"].get("host"), sort_keys=True)] = m["meta"].get("host")
                dates.append(m["meta"]["run"]["finished"])
                code = m["meta"].get("code") or {}
                if code.get("git_commit"):
                    commits.add(code["git_commit"][:12] + (" (with uncommitted changes)" if code["dirty"] else ""))
                if m["meta"].get("load_avg_1m") is not None:
                    loads.append(m["meta"]["load_avg_1m"])
            rows.append({"method": mdir.name,
                         "version": first.get("method", {}).get("version"),
                         "params": first.get("method", {}).get("params"),
                         "runs": len(runs), "failed": len(runs) - len(done), "errors": errors,
                         "cells": cells})
            if metrics:
                curves.setdefault(task.name, {})[mdir.name] = metrics[0].get("curves", {})
        _check_columns(task, task_metrics, suite_file)
        rank_dir = None
        for r in rows:
            c = r["cells"][task.rank_by]
            rank_dir = rank_dir or c.direction
        sign = -1.0 if (rank_dir or "higher") == "higher" else 1.0
        rows.sort(key=lambda r: (r["cells"][task.rank_by].mean is None,
                                 sign * (r["cells"][task.rank_by].mean or 0.0), r["method"]))
        for i, r in enumerate(rows):
            r["rank"] = i + 1 if r["cells"][task.rank_by].mean is not None else None
        info = {}
        for col in task.columns:
            cells = [r["cells"][col] for r in rows]
            info[col] = {"direction": next((c.direction for c in cells if c.direction), None),
                         "unit": next((c.unit for c in cells if c.unit), None)}
        tasks.append({"name": task.name, "title": task.title, "rank_by": task.rank_by,
                      "columns": list(task.columns), "column_info": info, "rows": rows})
    meta = {"suite": suite.suite, "suite_version": suite.version, "suite_sha256": record["sha256"],
            "frozen": record["frozen"], "description": suite.description,
            "skyscan_version": __version__, "datasets": list(datasets.values()),
            "hardware": list(hosts.values()),
            "runs_finished": [min(dates), max(dates)] if dates else None,
            "load_avg_1m": [min(loads), max(loads)] if loads else None,
            "code": sorted(commits)}
    meta["command"] = bench_command(suite, tasks)
    return {"meta": meta, "tasks": tasks, "curves": curves}


def bench_command(suite: Suite, tasks: list[dict]) -> str:
    """The ``skyscan bench`` command that runs what these results hold: the methods that have runs
    (named unless the suite lists exactly them; a ``*`` suite ranks whatever is registered, and
    the reports are usually of a chosen few) and the tasks, where only some were run."""
    methods = sorted({r["method"] for t in tasks for r in t["rows"]})
    run = [t["name"] for t in tasks if t["rows"]]
    cmd = f"skyscan bench {suite.suite} --out DIR"
    if methods and sorted(suite.methods) != methods:
        cmd += " --methods " + " ".join(methods)
    if run and len(run) < len(tasks):
        cmd += " --tasks " + " ".join(run)
    return cmd


def results_json(data: dict) -> dict:
    """``results.json``: per task the fixed columns and the ranked rows, values in column order."""
    out_tasks = []
    for t in data["tasks"]:
        rows = []
        for r in t["rows"]:
            values = {c: {"mean": r["cells"][c].mean, "interval_95": r["cells"][c].interval,
                          "n": r["cells"][c].n, "direction": r["cells"][c].direction,
                          "unit": r["cells"][c].unit} for c in t["columns"]}
            rows.append({"rank": r["rank"], "method": r["method"], "version": r["version"],
                         "runs": r["runs"], "failed": r["failed"], "errors": r["errors"],
                         "values": values})
        out_tasks.append({"name": t["name"], "title": t["title"], "rank_by": t["rank_by"],
                          "columns": ["rank", "method", *t["columns"]], "column_info": t["column_info"],
                          "rows": rows})
    return plain({"meta": data["meta"], "tasks": out_tasks})


def digits_for(value: float, unit: str | None) -> int:
    """Decimals to show: 4 for ratios in [0, 1] (AUCs near 1 differ in the third), 0 for counts."""
    if unit == "-" and float(value).is_integer():
        return 0
    if unit == "1" and abs(value) <= 1:
        return 4
    return 3 if abs(value) < 10 else 1


def fmt(cell: Cell) -> str:
    if cell.mean is None:
        return "—"
    digits = digits_for(cell.mean, cell.unit)
    text = f"{cell.mean:.{digits}f}"
    if cell.interval is not None:
        text += f" ± {cell.interval:.{digits}f}"
    return text


def header(col: str, info: dict) -> str:
    direction, unit = info["direction"], info["unit"]
    unit_txt = f" [{unit}]" if unit and unit not in ("1", "-") else ""
    return f"{col.split('.', 1)[1]}{unit_txt} {ARROW.get(direction, '')}".strip()


def markdown_table(task: dict) -> str:
    cols = task["columns"]
    heads = [header(c, task["column_info"][c]) for c in cols]
    lines = ["| # | method | runs | " + " | ".join(heads) + " |",
             "|---:|---|---:|" + "---:|" * len(cols)]
    for r in task["rows"]:
        runs = f"{r['runs'] - r['failed']}/{r['runs']}"
        lines.append(f"| {r['rank'] or '—'} | {r['method']} | {runs} | "
                     + " | ".join(fmt(r["cells"][c]) for c in cols) + " |")
    return "\n".join(lines)


def markdown(data: dict) -> str:
    m = data["meta"]
    out = [f"# Leaderboard: {m['suite']} v{m['suite_version']}", "", m["description"], "",
           f"Suite file sha256 `{m['suite_sha256'][:16]}…`{'' if m['frozen'] else ' (not frozen: a draft)'};"
           f" skyscan {m['skyscan_version']}. Regenerate with `{m['command']}` and "
           f"`skyscan leaderboard DIR --out leaderboards/{m['suite']}`. The same numbers, sortable and "
           "with curves: [index.html](index.html); machine-readable: [results.json](results.json).", "",
           "↑: higher is better, ↓: lower is better. Values are the mean over a method's runs ± the "
           "95 % interval of the mean (Student t over shuffles or seeds; a single run shows the "
           "metric's own interval where it has one). Timings are wall times on the machine below.", ""]
    for t in data["tasks"]:
        rank = t["rank_by"]
        if not t["rows"]:
            out += [f"## {t['title']}", "", "Not run in these results.", ""]
            continue
        out += [f"## {t['title']}", "", f"Ranked by **{rank}**.", "", markdown_table(t), ""]
        for r in t["rows"]:
            for e in r["errors"]:
                out.append(f"- **{r['method']} failed**: `{e[:300]}`")
        out.append("")
    out += ["## Run metadata", ""]
    for h in m["hardware"]:
        if h:
            out.append(f"- host: {h.get('cpu')} ({h.get('cpu_count')} cores), {h.get('platform')}, "
                       f"Python {h.get('python')}, NumPy {h.get('numpy')}")
    for d in m["datasets"]:
        out.append(f"- dataset {d['name']} v{d['dataset_version']} (preset {d['preset']}, seed "
                   f"{d['seed']}): sha256 `{d['sha256']}`")
    if m["runs_finished"]:
        out.append(f"- runs finished {m['runs_finished'][0]} – {m['runs_finished'][1]} (UTC)")
    if m["code"]:
        out.append(f"- skyscan source: git commit {', '.join(m['code'])}")
    if m["load_avg_1m"]:
        out.append(f"- load average (1 min) at the end of each run: {m['load_avg_1m'][0]:g}–"
                   f"{m['load_avg_1m'][1]:g} on {m['hardware'][0].get('cpu_count') if m['hardware'] else '?'} "
                   "cores: the machine was shared, so timings are slower than on an idle one")
    return "\n".join(out) + "\n"


def html_page(data: dict, results: dict) -> str:
    template = resources.files("skyscan.bench").joinpath("leaderboard.html").read_text()
    payload = {"results": results, "curves": plain(data["curves"])}
    blob = json.dumps(payload, allow_nan=False).replace("</", "<\\/")
    return (template.replace("{{TITLE}}", html.escape(f"skyscan leaderboard: {data['meta']['suite']} "
                                                       f"v{data['meta']['suite_version']}"))
            .replace("{{DATA}}", blob))


def write_leaderboard(results_dir: Path, out: Path) -> dict:
    """Write README.md, index.html, results.json and meta.json into ``out``; return the data."""
    data = collect(results_dir)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = results_json(data)
    write_text(out / "results.json", json.dumps(res, indent=1, allow_nan=False) + "\n")
    write_text(out / "meta.json", json.dumps(plain(data["meta"]), indent=1) + "\n")
    write_text(out / "README.md", markdown(data))
    write_text(out / "index.html", html_page(data, res))
    return data
