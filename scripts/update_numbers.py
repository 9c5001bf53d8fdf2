#!/usr/bin/env python3
"""Re-measures the numbers of README.md, docs/*.md and docs/measurements/*.md and rewrites them in place.

A generated region is two HTML comments (invisible in rendered Markdown) around text the script writes:

    <!-- numbers:NAME                         (the markers may be indented, e.g. inside a list item)
    a template: Markdown with {field:format} fields of measurement NAME
    -->
    ...the template filled with the last measurement...
    <!-- /numbers:NAME measured at commit <hash>, <date>, load <1-min load average> -->

`python scripts/update_numbers.py NAME...` runs each named measurement's command (MEASUREMENTS below), parses
its output into fields and refills every region of that name, stamping the commit measured (with "+dirty"
when the work tree has uncommitted changes); templates may also use {commit}, {date} and {load}. `--list` shows the names, commands and fields; `--check` fails
when a region's template names a field its measurement does not give (no command is run).
Run it on an idle machine: the timings are wall time and the stamp records the load they were taken at.
"""

from __future__ import annotations

import argparse
import datetime
import os
import pathlib
import re
import subprocess
import sys
import tempfile

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
FILES = ["README.md", "docs/*.md", "docs/measurements/*.md"]
REGION = re.compile(r"(?P<indent>[ ]*)<!-- numbers:(?P<name>[\w-]+)\n(?P<template>.*?)\n[ ]*-->\n(?P<body>.*?)"
                    r"[ ]*<!-- /numbers:(?P=name)(?P<stamp>[^>]*)-->", re.DOTALL)


def _num(s: str) -> float:
    return float(s.rstrip("x%"))


def parse_liu_table1(out: str) -> dict:
    """Rows `frames method total [s] solve [s] iters status states dX ...` -> {method}_{frames}_s,
    {method}_{frames}_iters, {method}_{frames}_states, {method}_{frames}_dx, naive_over_{euler,manifold}_{frames}."""
    v: dict = {}
    row = r"^\s+(\d+)\s+(naive|euler|manifold)\s+([\d.]+)\s+[\d.]+\s+(\d+)\s+\w+\s+(\d+)\s+([\d.e-]+)"
    for m in re.finditer(row, out, re.MULTILINE):
        frames, method = m.group(1), m.group(2)
        v[f"{method}_{frames}_s"] = float(m.group(3))
        v[f"{method}_{frames}_iters"] = int(m.group(4))
        v[f"{method}_{frames}_states"] = int(m.group(5))
        v[f"{method}_{frames}_dx"] = float(m.group(6))
    for frames in {k.split("_")[1] for k in v if k.startswith("naive_")}:
        for other in ("euler", "manifold"):
            if f"{other}_{frames}_s" in v:
                v[f"naive_over_{other}_{frames}"] = v[f"naive_{frames}_s"] / v[f"{other}_{frames}_s"]
    return v


def parse_demo(out: str) -> dict:
    v: dict = {}
    m = re.search(r"rendering ([\d.]+) s of '[\w-]+' \(seed \d+, (\d+) frames", out)
    if m:
        v.update(duration_s=float(m.group(1)), frames=int(m.group(2)))
    m = re.search(r"ATE \(se3, \d+ poses\): rmse ([\d.]+) cm", out)
    if m:
        v["ate_cm"] = float(m.group(1))
    m = re.search(r"render ([\d.]+) s, run ([\d.]+) s \(([\d.]+)x real time; front-end ([\d.]+) ms/frame, back-end "
                  r"([\d.]+) ms/keyframe\), total ([\d.]+) s", out)
    if m:
        keys = ("render_s", "run_s", "realtime_factor", "frontend_ms", "backend_ms", "total_s")
        v.update(zip(keys, map(float, m.groups())))
    m = re.search(r"holds ([\d.]+) MB", out)
    if m:
        v["kept_mb"] = float(m.group(1))
    m = re.search(r"deleted the rendered sequence \((\d+) MB\)", out)
    if m:
        v["images_mb"] = float(m.group(1))
    return v


def parse_martinelli_ekf(out: str) -> dict:
    """The first table (median final position error and fraction diverged per scale and attitude error) ->
    pos_s{100 scale}_a{deg}, div_s{100 scale}_a{deg} (e.g. div_s120_a0); trials, duration_s, seconds (wall);
    final_att_min/max over the grid; the closed-form starts' ranges cf_{scale,att,pos,final_att}_{min,max}."""
    v: dict = {}
    m = re.search(r"martinelli-ekf: (\d+) trajectories of ([\d.]+) s \(seed \d+, (\d+) s\)", out)
    if m:
        v.update(trials=int(m.group(1)), duration_s=float(m.group(2)), seconds=float(m.group(3)))
    lines = out.splitlines()
    head = next((i for i, ln in enumerate(lines) if ln.strip().startswith("scale / att")), None)
    if head is None:
        return v
    atts = [int(float(a)) for a in lines[head].split("]")[1].split()]
    for ln in lines[head + 1:]:
        cells = re.findall(r"([\d.]+) \(([\d.]+)\)", ln)
        if not cells:
            break
        s = round(100 * float(ln.split()[0]))
        for a, (pos, div) in zip(atts, cells):
            v[f"pos_s{s}_a{a}"], v[f"div_s{s}_a{a}"] = float(pos), float(div)
    k = next((i for i, ln in enumerate(lines) if ln.startswith("median final attitude error")), None)
    if k is not None:
        att = [float(x) for ln in lines[k + 2:k + 2 + len(SCALES_PCT)] for x in ln.split()[1:]]
        v.update(final_att_min=min(att), final_att_max=max(att))
    cf = [ln.split() for ln in lines if re.match(r"^\s+\d+\s+[\d.]+\s+[\d.]+\s+[\d.]+\s+[\d.]+$", ln)]
    if cf:
        cols = np.array([[float(x) for x in row[1:]] for row in cf])
        for j, name in enumerate(("cf_scale", "cf_att", "cf_pos", "cf_final_att")):
            v[f"{name}_min"], v[f"{name}_max"] = cols[:, j].min(), cols[:, j].max()
    return v


SCALES_PCT = (80, 90, 100, 110, 120, 130)


def parse_incremental_growth(out: str) -> dict:
    """Rows `keyframes tail-median tail-p95 median p95 tree-MB KB/keyframe RSS-MB` of
    bench/bench_incremental_growth.py -> tail_med_{n}, tail_p95_{n}, med_{n}, p95_{n}, tree_mb_{n},
    kb_per_kf_{n}, rss_mb_{n} (n: the keyframes asked for, 600 for 601)."""
    v: dict = {}
    row = r"^\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+(\d+)\s*$"
    for m in re.finditer(row, out, re.MULTILINE):
        n = int(m.group(1)) - 1
        keys = ("tail_med", "tail_p95", "med", "p95", "tree_mb", "kb_per_kf", "rss_mb")
        v.update({f"{k}_{n}": float(x) for k, x in zip(keys, m.groups()[1:], strict=True)})
    return v


def parse_incremental_isam2(out: str) -> dict:
    """The incremental table of bench/bench_backend.py: rows `gtsam ISAM2, <vision> factors  median p95 total
    final` and `previo IncrementalSmoother, <model>  median p95 total final causal ratio ratio` ->
    isam2_{vision}_{med,p95,total,ate}, previo_{model}_{med,p95,total,ate,causal}, ratio_{model}_{med,p95}
    (times in ms and s, ATE in cm); with --converged also the lines `converged <vision>/<model>: ISAM2 A cm,
    previo B cm` -> isam2_{vision}_map, previo_{model}_map, and `final estimate to its graph's MAP
    <vision>/<model> (...): ISAM2 A cm, previo B cm` -> isam2_{vision}_to_map, previo_{model}_to_map."""
    v: dict = {}
    num = r"\s+([\d.]+)"
    for m in re.finditer(rf"^gtsam ISAM2, (\w+) factors{num * 4}\s*$", out, re.MULTILINE):
        v.update({f"isam2_{m.group(1)}_{k}": float(x) for k, x in zip(("med", "p95", "total", "ate"), m.groups()[1:], strict=True)})
    for m in re.finditer(rf"^previo IncrementalSmoother, (\w+){num * 5}\s+([\d.]+)x\s+([\d.]+)x\s*$", out, re.MULTILINE):
        keys = ("med", "p95", "total", "ate", "causal")
        v.update({f"previo_{m.group(1)}_{k}": float(x) for k, x in zip(keys, m.groups()[1:6], strict=True)})
        v[f"ratio_{m.group(1)}_med"], v[f"ratio_{m.group(1)}_p95"] = float(m.group(7)), float(m.group(8))
    for m in re.finditer(r"^converged (\w+)/(\w+): ISAM2 ([\d.]+) cm, previo ([\d.]+) cm\s*$", out, re.MULTILINE):
        v[f"isam2_{m.group(1)}_map"], v[f"previo_{m.group(2)}_map"] = float(m.group(3)), float(m.group(4))
    for m in re.finditer(r"^final estimate to its graph's MAP (\w+)/(\w+) \([^)]*\): ISAM2 ([\d.]+) cm, previo ([\d.]+) cm\s*$",
                         out, re.MULTILINE):
        v[f"isam2_{m.group(1)}_to_map"], v[f"previo_{m.group(2)}_to_map"] = float(m.group(3)), float(m.group(4))
    return v


# name -> (arguments of `previo`, parser, what it costs)
MEASUREMENTS = {
    "liu-table1": (["reproduce", "liu-table1", "--out", "{tmp}/liu"], parse_liu_table1, "~5 s CPU"),
    "demo": (["demo", "--out", "{tmp}/demo", "--quiet"], parse_demo, "~30 s CPU"),
    "martinelli-ekf": (["reproduce", "martinelli-ekf", "--out", "{tmp}/ekf"], parse_martinelli_ekf, "~90 s CPU"),
    "incremental-growth": (["bench", "--dir", str(REPO), "incremental_growth"], parse_incremental_growth,
                           "~2 min CPU, ~2 GB"),
    "incremental-isam2": (["bench", "--dir", str(REPO), "bench_backend", "--", "--repeats", "1", "--no-batch"],
                          parse_incremental_isam2, "~1 min CPU"),
    "incremental-reobserved": (["bench", "--dir", str(REPO), "bench_backend", "--", "--repeats", "1", "--no-batch",
                                "--reobserved", "--no-smart", "--converged"], parse_incremental_isam2, "~5 min CPU"),
}


def run_previo(args: list[str]) -> str:
    """Runs `previo ARGS` from this checkout's python/ (when it holds the compiled core, as a development
    tree does), else the installed package; returns stdout (stderr passes through)."""
    env = dict(os.environ)
    if list((REPO / "python" / "previo").glob("_core*")):
        env["PYTHONPATH"] = os.pathsep.join([str(REPO / "python"), *filter(None, [env.get("PYTHONPATH")])])
    r = subprocess.run([sys.executable, "-m", "previo.cli", *args], env=env, cwd=REPO, stdout=subprocess.PIPE, check=False,
                       text=True)
    if r.returncode != 0:
        raise SystemExit(f"update_numbers: `previo {' '.join(args)}` failed ({r.returncode}):\n{r.stdout}")
    return r.stdout


def provenance() -> dict:
    """commit (short hash, "+dirty" with uncommitted changes outside the rewritten files and the saved outputs), date, load (1-min
    load average): given to every template too, e.g. to say the load a timing was taken at."""
    def git(*a):
        return subprocess.run(["git", *a], cwd=REPO, capture_output=True, text=True, check=False).stdout.strip()

    commit = git("rev-parse", "--short", "HEAD") or "unknown"
    outputs = ":!tests/cli/data/*_output.txt"  # what --save-output writes
    if git("status", "--porcelain", "--untracked-files=no", "--", ".", *[f":!{f}" for f in FILES], outputs):
        commit += "+dirty"
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return {"commit": commit, "date": datetime.date.today().isoformat(), "load": load}


def stamp(p: dict) -> str:
    return f" measured at commit {p['commit']}, {p['date']}, load {p['load']:.1f} "


def rewrite(text: str, name: str, values: dict, stamp_text: str) -> tuple[str, int]:
    """The text with every region `name` refilled from values; (new text, regions rewritten)."""
    count = 0

    def fill(m):
        nonlocal count
        if m.group("name") != name:
            return m.group(0)
        count += 1
        body = m.group("template").format_map(values)
        ind = m.group("indent")
        return (f"{ind}<!-- numbers:{name}\n{m.group('template')}\n{ind}-->\n{body}\n"
                f"{ind}<!-- /numbers:{name}{stamp_text}-->")

    return REGION.sub(fill, text), count


def regions() -> list[tuple[pathlib.Path, str, str]]:
    """(file, name, template) of every generated region in FILES."""
    out = []
    for pattern in FILES:
        for path in sorted(REPO.glob(pattern)):
            out += [(path, m.group("name"), m.group("template")) for m in REGION.finditer(path.read_text())]
    return out


def template_fields(template: str) -> set[str]:
    import string

    return {f.split(".")[0].split("[")[0] for _, f, _, _ in string.Formatter().parse(template) if f}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help=f"measurements to re-run: {', '.join(MEASUREMENTS)}")
    ap.add_argument("--list", action="store_true", help="the measurements, their commands and regions")
    ap.add_argument("--check", action="store_true", help="every region names a known measurement (no command run)")
    ap.add_argument("--save-output", metavar="DIR", help="also write each command's output to DIR/<name>_output.txt "
                    "(paths relative to the checkout; tests/cli/data holds the ones the parser tests read)")
    args = ap.parse_args(argv)
    found = regions()
    if args.list or args.check:
        bad = [(p, n) for p, n, _ in found if n not in MEASUREMENTS]
        for name, (cmd, _, cost) in MEASUREMENTS.items():
            where = sorted({str(p.relative_to(REPO)) for p, n, _ in found if n == name})
            if args.list:
                print(f"{name}: previo {' '.join(cmd)} ({cost}); regions in {', '.join(where) or 'none'}")
        for p, n in bad:
            print(f"{p.relative_to(REPO)}: region 'numbers:{n}' has no measurement", file=sys.stderr)
        return 1 if bad else 0
    unknown = [n for n in args.names if n not in MEASUREMENTS]
    if unknown or not args.names:
        ap.error(f"give measurement names among {', '.join(MEASUREMENTS)}" + (f" (unknown: {unknown})" if unknown else ""))
    save_dir = args.save_output
    for name in args.names:
        cmd, parse, cost = MEASUREMENTS[name]
        with tempfile.TemporaryDirectory() as tmp:
            args = [a.format(tmp=tmp) for a in cmd]
            print(f"== {name}: previo {' '.join(args)} ({cost})", flush=True)
            prov = provenance()  # the commit and load at the start of the measurement
            out = run_previo(args)
            values = {**prov, **parse(out)}
            stamp_text = stamp(prov)
        if save_dir:
            (pathlib.Path(save_dir) / f"{name.replace('-', '_')}_output.txt").write_text(out.replace(f"{REPO}/", ""))
        for path in sorted({p for p, n, _ in found if n == name}):
            missing = set().union(*(template_fields(t) for p, n, t in found if p == path and n == name)) - set(values)
            if missing:
                raise SystemExit(f"update_numbers: {name} gave no {sorted(missing)} for {path.relative_to(REPO)}; "
                                 f"it gave {sorted(values)}")
            text, count = rewrite(path.read_text(), name, values, stamp_text)
            path.write_text(text)
            print(f"   rewrote {count} region(s) in {path.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
