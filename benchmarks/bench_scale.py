"""Scale: loading, training, feedback and the protocol against table size, and the protocol on a Dask cluster.

    .venv/bin/python benchmarks/make_large_table.py --strokes 10000 100000 1000000 --out /tmp/nnfb-large
    .venv/bin/python benchmarks/bench_scale.py curve --tables /tmp/nnfb-large/mastoidectomy_{10k,100k,1m}.csv
    .venv/bin/python benchmarks/bench_scale.py cluster --data sample_data/mastoidectomy.csv

``curve`` measures, per table: loading the CSV (wall, CPU, peak memory above the process before loading, against
the file's size); training the network and the forest (each alone); NNFB feedback on every stroke of the table
with a network trained on the smallest table — the library call (strokes/s) and the whole ``feedback`` command
writing CSV; and one fold of the protocol (``benchmark --test-novices 1 --max-test-strokes K``). ``cluster`` runs
the protocol on D1 three ways — ``--jobs 1``, ``--jobs 2``, and a ``dask scheduler`` with two ``dask worker``
processes (``--scheduler``) — and checks that the effectiveness tables are identical. Every measurement runs in a
fresh process (``os.wait4`` gives its CPU time and peak resident memory); ``--repeat`` takes the median. The
machine is shared, so each row records the load average, and CPU time is given beside wall time.

Prints Markdown; ``--out`` writes every measurement as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PYTHON = sys.executable
METHODS = "nnfb,rr,ri,sv,ilp"


def load_average() -> float:
    return os.getloadavg()[0]


def run(cmd: list[str], *, stdout: Any = subprocess.DEVNULL, env: dict[str, str] | None = None) -> dict[str, Any]:
    """Run ``cmd`` to the end: wall and CPU seconds (its own and its reaped children's), peak RSS (MB)."""
    load = load_average()
    started = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=stdout, stderr=subprocess.PIPE, env=env, text=True)
    stderr = proc.stderr.read() if proc.stderr else ""
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - started
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{stderr[-2000:]}")
    return {
        "wall": wall,
        "cpu": usage.ru_utime + usage.ru_stime,
        "peak_mb": usage.ru_maxrss / 1024,
        "load": (load + load_average()) / 2,
    }


# A child process measures one library step: wall, CPU, resident memory before it and its peak during it (Linux:
# writing 5 to /proc/self/clear_refs resets the peak, VmHWM, so what the setup used does not count).
_STEP = textwrap.dedent(
    """
    import json, sys, time
    sys.path.insert(0, {root!r})

    def status_mb(key):
        with open("/proc/self/status") as handle:
            line = next(line for line in handle if line.startswith(key + ":"))
        return int(line.split()[1]) / 1024

    {setup}
    with open("/proc/self/clear_refs", "w") as handle:
        handle.write("5")
    before, wall0, cpu0 = status_mb("VmRSS"), time.perf_counter(), time.process_time()
    {step}
    out = {{"wall": time.perf_counter() - wall0, "cpu": time.process_time() - cpu0, "rss_before_mb": before,
            "peak_mb": status_mb("VmHWM")}}
    out["step_peak_mb"] = out["peak_mb"] - before
    out.update(extra if "extra" in dir() else {{}})
    print(json.dumps(out))
    """
)


def step(setup: str, code: str) -> dict[str, Any]:
    """Run a library step in a fresh interpreter; its measurements (see ``_STEP``)."""
    script = _STEP.format(root=str(ROOT), setup=textwrap.dedent(setup).strip(), step=textwrap.dedent(code).strip())
    load = load_average()
    result = subprocess.run([PYTHON, "-c", script], cwd=ROOT, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"step failed:\n{result.stderr[-3000:]}")
    out = json.loads(result.stdout.strip().splitlines()[-1])
    out["load"] = (load + load_average()) / 2
    return out


def median_of(repeat: int, measure: Any) -> dict[str, Any]:
    """The median of each number over ``repeat`` measurements (the load: its range)."""
    runs = [measure() for _ in range(repeat)]
    out = {k: statistics.median(r[k] for r in runs) for k in runs[0] if isinstance(runs[0][k], (int, float))}
    out["load_range"] = [round(min(r["load"] for r in runs), 1), round(max(r["load"] for r in runs), 1)]
    out["runs"] = len(runs)
    return out


# -- the scale curve ----------------------------------------------------------------------------------------------


def measure_load(path: Path, repeat: int) -> dict[str, Any]:
    setup = "from nnfb.data import load_strokes"
    out = median_of(repeat, lambda: step(setup, f"table = load_strokes({str(path)!r}, require_labels=True)"))
    out["csv_mb"] = path.stat().st_size / 2**20
    out["peak_over_csv"] = out["step_peak_mb"] / out["csv_mb"]
    return out


def measure_train(path: Path, kind: str, repeat: int) -> dict[str, Any]:
    setup = f"""
        from nnfb.bundle import train_bundle
        from nnfb.data import load_strokes
        table = load_strokes({str(path)!r}, require_labels=True)
    """
    return median_of(repeat, lambda: step(setup, f"bundle = train_bundle(table, kinds=({kind!r},), random_state=0)"))


def measure_feedback(model: Path, session: Path, repeat: int, whole: bool, chunk: int) -> dict[str, Any]:
    """NNFB on every stroke of ``session``: in chunks of ``chunk`` strokes through the library, results dropped
    after each chunk (what chunked output would hold); if ``whole``, also one library call and the ``feedback``
    command writing CSV (both hold every record at once)."""
    setup = f"""
        from nnfb.bundle import ModelBundle
        from nnfb.data import load_strokes
        from nnfb.feedback import generate_feedback
        bundle = ModelBundle.load({str(model)!r})
        session = load_strokes({str(session)!r}, features=bundle.feature_names, schema=bundle.schema)
    """
    chunked_code = f"""
        records = 0
        for start in range(0, len(session), {chunk}):
            rows = list(range(start, min(start + {chunk}, len(session))))
            records += len(generate_feedback(bundle, session, methods="nnfb", rows=rows).results)
        extra = {{"records": records}}
    """
    out: dict[str, Any] = {"chunked": median_of(repeat, lambda: step(setup, chunked_code)), "chunk": chunk}
    out["chunked"]["strokes_per_s"] = out["chunked"]["records"] / out["chunked"]["wall"]
    if not whole:
        return out
    code = """
        run = generate_feedback(bundle, session, methods="nnfb")
        extra = {"records": len(run.results)}
    """
    library = median_of(repeat, lambda: step(setup, code))
    library["strokes_per_s"] = library["records"] / library["wall"]
    out_file = Path(tempfile.gettempdir()) / f"nnfb-scale-feedback-{os.getpid()}.csv"
    try:
        cli = median_of(
            repeat,
            lambda: run(
                [
                    PYTHON,
                    "-m",
                    "nnfb",
                    "feedback",
                    "--model",
                    str(model),
                    "--session",
                    str(session),
                    "--method",
                    "nnfb",
                    "--format",
                    "csv",
                    "--out",
                    str(out_file),
                ]
            ),
        )
        cli["output_mb"] = out_file.stat().st_size / 2**20
    finally:
        out_file.unlink(missing_ok=True)
    return {**out, "library": library, "cli": cli}


def measure_fold(path: Path, max_test_strokes: int, repeat: int) -> dict[str, Any]:
    out_file = Path(tempfile.gettempdir()) / f"nnfb-scale-fold-{os.getpid()}.json"
    folds: list[dict[str, Any]] = []

    def once() -> dict[str, Any]:
        measured = run(
            [
                PYTHON,
                "-m",
                "nnfb",
                "benchmark",
                "--data",
                str(path),
                "--test-novices",
                "1",
                "--methods",
                METHODS,
                "--max-test-strokes",
                str(max_test_strokes),
                "--seed",
                "0",
                "--no-progress",
                "--out",
                str(out_file),
            ]
        )
        fold = json.loads(out_file.read_text(encoding="utf-8"))["results"][0]["folds"][0]
        folds.append(fold)
        measured["train_seconds"] = fold["train_seconds"]
        measured["search_seconds"] = sum(m["seconds_mean"] * m["n_strokes"] for m in fold["methods"])
        return measured

    try:
        out = median_of(repeat, once)
    finally:
        out_file.unlink(missing_ok=True)
    out["n_train"] = folds[0]["n_train"]
    out["novice"] = folds[0]["novice"]
    out["per_method_seconds"] = {m["method"]: m["seconds_mean"] for m in folds[0]["methods"]}
    return out


def curve(args: argparse.Namespace) -> dict[str, Any]:
    tables = sorted((Path(t) for t in args.tables), key=lambda p: p.stat().st_size)
    results: dict[str, Any] = {"tables": {}}
    model_dir = Path(tempfile.mkdtemp(prefix="nnfb-scale-model-"))
    session_dir = Path(tempfile.mkdtemp(prefix="nnfb-scale-sessions-"))
    # The network behind every feedback row is trained once, on the smallest table.
    if "feedback" in args.parts:
        run([PYTHON, "-m", "nnfb", "train", "--data", str(tables[0]), "--out", str(model_dir / "model")])
    for path in tables:
        n = _count_rows(path)
        print(f"{path.name}: {n} strokes", file=sys.stderr, flush=True)
        row: dict[str, Any] = {"strokes": n, "csv_mb": path.stat().st_size / 2**20}
        if "load" in args.parts:
            row["load"] = measure_load(path, args.repeat)
            print(f"  load {row['load']['wall']:.1f} s", file=sys.stderr, flush=True)
        trains = args.max_train_strokes is None or n <= args.max_train_strokes
        if "train" in args.parts and trains:
            row["train"] = {kind: measure_train(path, kind, args.repeat) for kind in ("nn", "forest")}
            print(
                f"  train {row['train']['nn']['wall']:.1f} / {row['train']['forest']['wall']:.1f} s",
                file=sys.stderr,
                flush=True,
            )
        if "feedback" in args.parts:
            session = session_dir / f"{path.stem}_session.csv"
            _without_label(path, session)
            whole = n <= args.max_whole_feedback
            row["feedback"] = measure_feedback(model_dir / "model", session, args.repeat, whole, args.feedback_chunk)
            session.unlink()
            print(
                f"  feedback {row['feedback']['chunked']['strokes_per_s']:.0f} strokes/s", file=sys.stderr, flush=True
            )
        if "fold" in args.parts and trains:
            row["fold"] = measure_fold(path, args.max_test_strokes, args.fold_repeat)
            print(f"  fold {row['fold']['wall']:.0f} s", file=sys.stderr, flush=True)
        results["tables"][path.name] = row
        if args.out:
            _write_json(args.out, results)
    return results


def _count_rows(path: Path) -> int:
    with path.open("rb") as handle:
        return sum(chunk.count(b"\n") for chunk in iter(lambda: handle.read(1 << 20), b"")) - 1


def _without_label(path: Path, out: Path) -> None:
    """The table as an unlabelled session (what a simulator exports for review)."""
    import pandas as pd

    pd.read_csv(path).drop(columns=["label"]).to_csv(out, index=False)


def curve_markdown(results: dict[str, Any]) -> str:
    rows = list(results["tables"].values())
    lines = [
        "| strokes | CSV MB | load s (CPU) | load peak MB (× CSV) | train nn s (CPU) | train forest s (CPU) | "
        "train peak MB nn / forest | NNFB strokes/s chunked (peak MB) | one call strokes/s (peak MB) | "
        "feedback CLI s (CPU), peak MB | fold s (CPU), peak MB | load |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [f"{r['strokes']:,}", f"{r['csv_mb']:.1f}"]
        load, train, feedback, fold = (r.get(k) for k in ("load", "train", "feedback", "fold"))
        if load:
            cells += [
                f"{load['wall']:.1f} ({load['cpu']:.1f})",
                f"{load['step_peak_mb']:.0f} ({load['peak_over_csv']:.1f}×)",
            ]
        else:
            cells += ["", ""]
        if train:
            cells += [f"{train[k]['wall']:.1f} ({train[k]['cpu']:.1f})" for k in ("nn", "forest")]
            cells.append(f"{train['nn']['step_peak_mb']:.0f} / {train['forest']['step_peak_mb']:.0f}")
        else:
            cells += ["", "", ""]
        if feedback:
            chunked, lib, cli = feedback["chunked"], feedback.get("library"), feedback.get("cli")
            cells.append(f"{chunked['strokes_per_s']:,.0f} ({chunked['step_peak_mb']:.0f})")
            cells.append(f"{lib['strokes_per_s']:,.0f} ({lib['step_peak_mb']:.0f})" if lib else "—")
            cells.append(f"{cli['wall']:.1f} ({cli['cpu']:.1f}), {cli['peak_mb']:.0f}" if cli else "—")
        else:
            cells += ["", "", ""]
        cells.append(f"{fold['wall']:.0f} ({fold['cpu']:.0f}), {fold['peak_mb']:.0f}" if fold else "")
        loads = [m["load_range"] for m in (load, *(train or {}).values(), (feedback or {}).get("chunked"), fold) if m]
        cells.append(f"{min(x[0] for x in loads):.0f}–{max(x[1] for x in loads):.0f}" if loads else "")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# -- the protocol on a cluster ------------------------------------------------------------------------------------


def _start(cmd: list[str], profiler: bool = False) -> subprocess.Popen[str]:
    # A worker imports nnfb from this checkout, as the README says: PYTHONPATH (the 'dask' script's sys.path
    # starts in the virtualenv's bin folder, not in the working directory); and runs without Dask's profiler.
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
        "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": str(profiler),
    }
    return subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, text=True, start_new_session=True, env=env
    )


def _stop(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _worker_cpu(address: str) -> float:
    """CPU seconds the cluster's worker processes have used so far."""
    from distributed import Client

    with Client(address, set_as_default=False, timeout=60) as client:
        return sum(client.run(time.process_time).values())


def cluster(args: argparse.Namespace) -> dict[str, Any]:
    work = Path(tempfile.mkdtemp(prefix="nnfb-scale-cluster-"))
    base = [
        PYTHON,
        "-m",
        "nnfb",
        "benchmark",
        "--data",
        str(args.data),
        "--test-novices",
        str(args.test_novices),
        "--seed",
        "0",
        "--no-progress",
    ]
    if args.max_test_strokes:
        base += ["--max-test-strokes", str(args.max_test_strokes)]
    runs: dict[str, Any] = {}
    for label, extra in (("jobs 1", ["--jobs", "1"]), ("jobs 2", ["--jobs", "2"])):
        md = work / f"{label.replace(' ', '')}.md"
        print(label, file=sys.stderr, flush=True)
        runs[label] = run([*base, *extra, "--markdown", str(md), "--out", str(md.with_suffix(".json"))])
        runs[label]["markdown"] = md
    port = args.port
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(PYTHON).with_name("dask"))
    for profiler in (False, True) if args.with_profiler else (False,):
        label = "dask 2 workers" + (", Dask's profiler on" if profiler else "")
        scheduler = _start([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"])
        workers = _start([dask, "worker", address, "--nworkers", "2", "--nthreads", "1", "--no-dashboard"], profiler)
        try:
            _wait_for_workers(address, 2)
            cpu_before = _worker_cpu(address)
            md = work / f"dask{'-profiler' if profiler else ''}.md"
            print(label, file=sys.stderr, flush=True)
            measured = run(
                [*base, "--scheduler", address, "--markdown", str(md), "--out", str(md.with_suffix(".json"))]
            )
            measured["worker_cpu"] = _worker_cpu(address) - cpu_before
            measured["markdown"] = md
            runs[label] = measured
        finally:
            _stop(workers)
            _stop(scheduler)
    reference = _effectiveness(runs["jobs 1"]["markdown"])
    for measured in runs.values():
        measured["identical_tables"] = _effectiveness(measured["markdown"]) == reference
        measured["seconds_protocol"] = json.loads(measured["markdown"].with_suffix(".json").read_text())["results"][0][
            "seconds"
        ]
        measured["markdown"] = str(measured["markdown"])
    return {"data": str(args.data), "test_novices": args.test_novices, "runs": runs, "tables": reference}


def _wait_for_workers(address: str, n: int) -> None:
    from distributed import Client

    deadline = time.monotonic() + 180
    while True:
        try:
            with Client(address, set_as_default=False, timeout=10) as client:
                client.wait_for_workers(n, timeout=180)
                client.run(exec, "import nnfb.evaluation.protocol")  # the workers' imports are not the run's
                return
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(1)


def _effectiveness(markdown: Path) -> str:
    text = markdown.read_text(encoding="utf-8")
    quality = text[text.index("Feedback quality") :].rsplit("\n`", 1)[0]
    return text[: text.index("**Table 2.**")] + quality


def cluster_markdown(results: dict[str, Any]) -> str:
    lines = [
        "| run | wall s | protocol s | CPU s (client + workers) | peak MB (largest process) | tables = jobs 1 | load |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, r in results["runs"].items():
        cpu = r["cpu"] + r.get("worker_cpu", 0.0)
        lines.append(
            f"| {label} | {r['wall']:.0f} | {r['seconds_protocol']:.0f} | {cpu:.0f} | {r['peak_mb']:.0f} | "
            f"{'yes' if r['identical_tables'] else 'NO'} | {r['load']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def _write_json(path: str, results: dict[str, Any]) -> None:
    target = Path(path)
    temporary = target.with_name(f".{target.name}.tmp")
    temporary.write_text(json.dumps(results, indent=2, default=str), encoding="utf-8")
    os.replace(temporary, target)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("curve", help="load, train, feedback and one protocol fold against table size")
    c.add_argument("--tables", nargs="+", required=True, metavar="CSV")
    c.add_argument(
        "--parts",
        nargs="+",
        default=["load", "train", "feedback", "fold"],
        choices=["load", "train", "feedback", "fold"],
    )
    c.add_argument("--repeat", type=int, default=3, help="measurements per step (median)")
    c.add_argument("--fold-repeat", type=int, default=1, help="protocol folds per table (median)")
    c.add_argument("--max-test-strokes", type=int, default=300, metavar="K", help="test strokes of the fold")
    c.add_argument("--feedback-chunk", type=int, default=10_000, metavar="N", help="strokes per feedback chunk")
    c.add_argument(
        "--max-whole-feedback",
        type=int,
        default=200_000,
        metavar="N",
        help="largest table also given feedback in one call (which holds every record: ~7 KB a stroke)",
    )
    c.add_argument(
        "--max-train-strokes",
        type=int,
        default=None,
        metavar="N",
        help="train and run a fold only on tables of at most N strokes (larger: load and feedback)",
    )
    c.add_argument("--out", metavar="JSON")
    k = sub.add_parser("cluster", help="the protocol with 1 and 2 processes and on a two-worker Dask cluster")
    k.add_argument("--data", type=Path, default=ROOT / "sample_data" / "mastoidectomy.csv")
    k.add_argument("--test-novices", type=int, default=3)
    k.add_argument("--max-test-strokes", type=int, default=None)
    k.add_argument("--port", type=int, default=8786 + 17)
    k.add_argument("--with-profiler", action="store_true", help="also run with Dask's profiler on (its default)")
    k.add_argument("--out", metavar="JSON")
    args = parser.parse_args(argv)
    if args.command == "curve":
        results = curve(args)
        print(curve_markdown(results))
    else:
        results = cluster(args)
        print(cluster_markdown(results))
    if args.out:
        _write_json(args.out, results)


if __name__ == "__main__":
    main()
