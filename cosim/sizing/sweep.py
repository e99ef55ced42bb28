"""Parameter studies as independent runs on dask.distributed, appended to a CSV file as they finish.

Each run is keyed by ``run_id`` (``study.run_id``); results are appended one row per finished run
(flushed at once), so an interrupted sweep resumes where it stopped. Runs recorded with status
"error" are kept, and only rerun with ``retry_failed``. After each sweep the whole CSV is also
written as Parquet (typed columns). Workers need ``cosim`` importable, nothing else: the catalog
and, for the cosim engine, the FMUs are sent to them as bytes (``payload``, the result of one task
of the sweep that every run depends on) and written, checked by hash, into each host's private
per-user cache (``materialized``). No wait on the cluster is unbounded: connecting is bounded by
``SCHEDULER_TIMEOUT``, and the sweep stops (``SweepStopped``) when no run finishes for its
``timeout``.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import hashlib
import logging
import math
import os
import re
import secrets
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import CancelledError
from dataclasses import dataclass
from pathlib import Path

from cosim.catalog.load import CATALOG_PATH
from cosim.physics.errors import CosimError
from cosim.sizing.assessment import assess
from cosim.sizing.cases import check
from cosim.sizing.engines import ENGINES, fmu_dir, run
from cosim.sizing.study import (
    PARAMETERS,
    RESULT_COLUMNS,
    TEXT_RESULTS,
    Study,
    SweepError,
    conditions_for,
    scenario_for,
)
from cosim.tools.cache import private_dir, publish


def _one_line(text: str) -> str:
    return " | ".join(line.strip() for line in str(text).strip().splitlines() if line.strip())


CATALOG_NAME = "motors.toml"


def payload(catalog: str | Path, fmus: str | Path | None = None) -> dict[str, bytes]:
    """File name -> bytes of what a worker needs besides ``cosim``: the catalog as ``motors.toml``
    and, when ``fmus`` (a folder) is given, its FMUs."""
    files = {CATALOG_NAME: Path(catalog).read_bytes()}
    if fmus is not None:
        files.update({path.name: path.read_bytes() for path in sorted(Path(fmus).glob("*.fmu"))})
    return files


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _holds(path: Path, digest: str) -> bool:
    """True if the file ``path`` exists and its bytes hash to ``digest``."""
    try:
        return _sha256(path.read_bytes()) == digest
    except OSError:
        return False


def materialized(files: dict[str, bytes]) -> Path:
    """A folder of the private per-user cache (``cosim.tools.cache.private_dir``) holding ``files``,
    named by their content hash, so each host writes a payload once and reuses it. Every file is
    checked against the hash of its shipped bytes before use and rewritten (write, then rename)
    when it differs or is missing."""
    hashes = {name: _sha256(data) for name, data in files.items()}
    digest = hashlib.sha256("".join(f"{name}\0{hashes[name]}\0" for name in sorted(files)).encode())
    folder = private_dir("payload", digest.hexdigest()[:16])
    for name, data in files.items():
        target = folder / name
        if not _holds(target, hashes[name]):
            publish(target, lambda partial, data=data: partial.write_bytes(data))
    return folder


def _payload(files: dict[str, bytes]) -> dict[str, bytes]:
    """The payload task: its result, held by one worker, is fetched by the others as a dependency."""
    return files


def run_shipped(params: dict, files: dict[str, bytes]) -> dict:
    """``run_case`` on a worker from shipped ``files`` (``payload``): catalog and FMUs written locally first."""
    folder = materialized(files)
    fmus = str(folder) if any(name.endswith(".fmu") for name in files) else None
    return run_case(params, str(folder / CATALOG_NAME), fmus)


def run_case(params: dict, catalog_path: str = str(CATALOG_PATH), fmus: str | None = None) -> dict:
    """Run one case and return its result row; any exception becomes a row with status "error"."""
    start = time.perf_counter()
    row = {k: params[k] for k in params}
    try:
        scenario, sheet = scenario_for(params, catalog_path)
        check(scenario)
        fmu_path = Path(fmus) if fmus and Path(fmus).is_dir() else None
        a = assess(run(scenario, params["engine"], fmu_path), scenario, sheet, conditions_for(params))
    except Exception as err:  # noqa: BLE001 - a failed run is recorded, never dropped
        tb = traceback.extract_tb(err.__traceback__)[-1]
        row.update(status="error", verdict="fail", failing="error",
                   error=_one_line(f"{type(err).__name__}: {err} (at {Path(tb.filename).name}:{tb.lineno})"))
    else:
        row.update(status="ok", error="", verdict=a["verdict"], failing=";".join(a["failing"]),
                   unchecked=";".join(a["unchecked"]), reasons=_one_line("; ".join(a["reasons"])),
                   saturation_s=a["saturation_s"], rms_tau_em_Nm=a["rms"]["tau_em_Nm"],
                   rms_current_A=a["rms"]["current_A"], copper_loss_W=a["energy"]["copper_loss_W"],
                   electrical_energy_J=a["energy"]["electrical_energy_J"],
                   winding_temperature_C=a["winding"]["T_peak_C"], **a["table2"], **a["table3"],
                   **{f"margin_{c}": m for c, m in a["margins"].items()})
    row["elapsed_s"] = time.perf_counter() - start
    return row


# ----------------------------------------------------------------------------------- the sweep

@dataclass
class SweepSummary:
    """What a sweep did: runs in the study, already in the file, computed now, errors now, left."""

    path: Path
    total: int
    resumed: int
    computed: int
    errors: int
    remaining: int


#: CSV header: the result columns, then every parameter and the engine.
HEADER = [*RESULT_COLUMNS, *PARAMETERS, "engine"]
#: Columns that hold text; every other column is a float64 (empty cells null).
TEXT_COLUMNS = {*TEXT_RESULTS, "engine", *(name for name, (_, choices) in PARAMETERS.items() if choices is not None)}
RUN_ID = re.compile(r"[0-9a-f]{16}")


def _row_problem(row: dict) -> str | None:
    """Why a parsed results row cannot be trusted, or None."""
    if None in row:                                 # DictReader's key of the fields beyond the header
        return f"more than {len(HEADER)} fields"
    missing = sum(value is None for value in row.values())
    if missing:
        return f"{len(HEADER) - missing} of {len(HEADER)} fields"
    if not RUN_ID.fullmatch(row["run_id"]):
        return f"run_id {row['run_id']!r} is not 16 hex digits"
    if row["status"] not in ("ok", "error"):
        return f"status {row['status']!r} is neither ok nor error"
    for name in HEADER:
        if name not in TEXT_COLUMNS and row[name] not in ("", "None"):
            try:
                float(row[name])
            except ValueError:
                return f"{name} = {row[name]!r} is not a number"
    return None


def read_results(path: Path, header: list[str]) -> list[dict]:
    """Rows of an existing results file; a torn last line (an interrupted write: no newline at the
    end of the file) is cut off, the only repair made.

    Raises SweepError if the file's header is not ``header`` (another study's file), or naming the
    line of the first row that is damaged (a field missing or extra, a run_id or status or number
    that does not parse, a run listed twice): such a file is refused, never half trusted.
    """
    if not path.exists() or path.stat().st_size == 0:
        return []
    data = path.read_bytes()
    if not data.endswith(b"\n"):
        with open(path, "r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)
    damaged = (f"{path} is damaged at line {{}}: {{}}; remove that line (its run is computed again) "
               "or write to another results file")
    rows, lines = [], {}
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        try:
            if reader.fieldnames != header:
                raise SweepError(f"{path}: its columns are not this study's; "
                                 "write to another results file or remove this one")
            for row in reader:
                problem = _row_problem(row)
                if problem is None and row["run_id"] in lines:
                    problem = f"run {row['run_id']} is also on line {lines[row['run_id']]}"
                if problem:
                    raise SweepError(damaged.format(reader.line_num, problem))
                lines[row["run_id"]] = reader.line_num
                rows.append(row)
        except (csv.Error, UnicodeDecodeError) as err:
            raise SweepError(damaged.format(reader.line_num + 1, f"not CSV text ({err})")) from None
    return rows


def _write_rows(path: Path, header: list[str], rows: list[dict]) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, header)
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, path)


#: [s] how long a sweep tries to reach a given scheduler
SCHEDULER_TIMEOUT = 10.0
#: [s] default of how long a sweep waits for the next run to finish before it stops
RESULT_TIMEOUT = 600.0


class SweepStopped(CosimError, RuntimeError):
    """The cluster stopped answering or cancelled runs part-way; the rows finished so far are written."""


def check_workers(workers: int) -> None:
    """Refuse a local cluster of fewer than 1 or more than ``4 x cores`` worker processes."""
    most = 4 * (os.cpu_count() or 1)
    if not 1 <= workers <= most:
        raise SweepError(f"--workers {workers}: a local cluster has 1 to {most} worker processes on this host "
                         f"({os.cpu_count()} cores); for more, start a cluster and give --scheduler")


def _client(scheduler: str | None, workers: int):
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            return Client(scheduler, timeout=SCHEDULER_TIMEOUT), None
        except (ValueError, TypeError) as err:
            raise SweepError(f"--scheduler {scheduler!r} is not a dask scheduler address ({err}); "
                             "give one like tcp://host:8786") from None
        except (OSError, TimeoutError) as err:
            raise SweepError(f"cannot reach the dask scheduler at {scheduler!r} within {SCHEDULER_TIMEOUT:g} s "
                             f"({type(err).__name__}: {err}); is it running, and is the address right?") from None
    check_workers(workers)
    # The worker processes start with SIGINT ignored: Ctrl-C in a terminal reaches the whole process
    # group, and this process, not each worker, then stops the sweep and closes the cluster.
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if in_main_thread else None
    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.CRITICAL)
    finally:
        if in_main_thread:
            signal.signal(signal.SIGINT, previous)
    return Client(cluster, timeout=SCHEDULER_TIMEOUT), cluster


def _completed(futures, timeout: float):
    """The futures as they finish; TimeoutError when none finishes for ``timeout`` seconds."""
    from distributed import as_completed

    pending = as_completed(futures)
    last = time.monotonic()
    while not pending.is_empty():
        if pending.has_ready():
            last = time.monotonic()
            yield next(pending)
        elif time.monotonic() - last > timeout:
            raise TimeoutError
        else:
            time.sleep(0.05)


@contextlib.contextmanager
def _sole_writer(path: Path):
    """Hold the lock ``<path>.lock`` (flock) for the sweep: SweepError if another sweep holds it
    (two sweeps appending to one file would write the same runs twice)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    lock_path = path.with_name(path.name + ".lock")
    with open(lock_path, "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(f"{path}: another sweep is writing it (it holds {lock_path}); wait for it to end "
                             "or write to another results file") from None
        yield


def run_sweep(study: Study, out: str | Path | None = None, client=None, scheduler: str | None = None,
              workers: int = 2, engine: str | None = None, retry_failed: bool = False,
              max_runs: int | None = None, progress: bool = True, fmus: str | Path | None = None,
              timeout: float = RESULT_TIMEOUT) -> SweepSummary:
    """Run the study's missing runs on dask and append one CSV row per finished run.

    ``client``: an existing dask Client; else one on ``scheduler`` (address), else a LocalCluster
    of ``workers`` processes with one thread each. Runs already in ``out`` (default
    ``<name>.csv``) are skipped; those with status "error" are rerun (their rows replaced) only with
    ``retry_failed``. ``max_runs`` caps the runs computed now. ``fmus``: the folder of the FMUs
    for the cosim engine (default: built into the private cache, ``engines.fmu_dir``); they and the catalog are
    sent to the workers as the result of one payload task of this sweep. The whole CSV is then
    also written as Parquet (``parquet_path``).

    Raises SweepStopped (after writing what finished) when no run finishes for ``timeout`` [s],
    the cluster cancels a run (a lost scheduler or lost data, not the run's own failure) or the
    sweep is interrupted (SIGINT, Ctrl-C).
    """
    from tqdm import tqdm

    if engine is not None and engine not in ENGINES:
        raise SweepError(f"engine {engine!r} is not one of {', '.join(ENGINES)}")
    if max_runs is not None and max_runs < 0:
        raise SweepError(f"max_runs (--max-runs) = {max_runs} must be >= 0")
    if not timeout > 0:
        raise SweepError(f"timeout (--timeout) = {timeout} s must be > 0")
    path = Path(out or f"{study.name}.csv")
    with _sole_writer(path):
        header = HEADER
        runs = study.runs(engine)
        existing = read_results(path, header)
        if retry_failed and any(r["status"] == "error" for r in existing):
            existing = [r for r in existing if r["status"] != "error"]
            _write_rows(path, header, existing)
        done = {r["run_id"] for r in existing}
        pending = [r for r in runs if r["run_id"] not in done]
        resumed = len(runs) - len(pending)
        todo = pending if max_runs is None else pending[:max_runs]
        computed = errors = 0
        if todo:
            if (engine or study.engine) == "cosim":
                fmus = fmu_dir() if fmus is None else fmu_dir(Path(fmus))
            else:
                fmus = None
            own_client, cluster = (client, None) if client is not None else _client(scheduler, workers)
            new_file = not path.exists() or path.stat().st_size == 0
                # Keys unique to this sweep: a key reused from an earlier sweep on the same client is
            # released by that sweep's futures after this one submitted it ("lost dependencies").
            token = secrets.token_hex(4)
            where = own_client.scheduler.address
            try:
                shipped = own_client.submit(_payload, payload(study.catalog, fmus), key=f"tvc-payload-{token}",
                                            pure=False)
                futures = {own_client.submit(run_shipped, r, shipped, key=f"tvc-run-{r['run_id']}-{token}",
                                             pure=False): r for r in todo}
                with open(path, "a", newline="") as f, \
                        tqdm(total=len(runs), initial=resumed, desc=study.name, unit="run", disable=not progress,
                             file=sys.stderr) as bar:
                    writer = csv.DictWriter(f, header, extrasaction="ignore")
                    if new_file:
                        writer.writeheader()
                    bar.set_postfix(resumed=resumed, errors=0)
                    for future in _completed(futures, timeout):
                        try:
                            row = future.result()
                        except CancelledError as err:
                            raise SweepStopped(
                                f"the cluster cancelled run {futures[future]['run_id']} ({err}) after {computed} of "
                                f"{len(todo)} runs, written to {path}; check the scheduler {where} and its "
                                "workers, then rerun to resume") from None
                        except Exception as err:  # noqa: BLE001 - e.g. the run killed its worker: record it
                            row = {**futures[future], "status": "error", "verdict": "fail", "failing": "error",
                                   "error": _one_line(f"{type(err).__name__}: {err}")}
                        writer.writerow(row)
                        f.flush()
                        os.fsync(f.fileno())
                        computed += 1
                        errors += row["status"] == "error"
                        bar.update(1)
                        bar.set_postfix(resumed=resumed, errors=errors)
            except TimeoutError:
                raise SweepStopped(
                    f"no run finished within {timeout:g} s ({computed} of {len(todo)} runs done, written to "
                    f"{path}); check that the scheduler {where} answers, that its workers are alive (their "
                    f"logs), and the load of the machines (here {os.getloadavg()[0]:.1f}); raise the wait "
                    "with --timeout; rerun to resume") from None
            except KeyboardInterrupt:
                raise SweepStopped(f"interrupted after {computed} of {len(todo)} runs, written to {path}; "
                                   "rerun to resume") from None
            finally:
                if client is None:
                    own_client.close()
                    if cluster is not None:
                        cluster.close()
                if path.exists():
                    write_parquet(path, parquet_path(path))
        elif path.exists():
            write_parquet(path, parquet_path(path))
        return SweepSummary(path, len(runs), resumed, computed, errors, len(pending) - computed)


def parquet_path(csv_path: str | Path) -> Path:
    """The Parquet copy of a results file: same name, suffix .parquet."""
    return Path(csv_path).with_suffix(".parquet")


def write_parquet(csv_path: str | Path, out: str | Path) -> Path:
    """The rows of a results CSV as a Parquet file with typed columns, replaced atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = read_results(Path(csv_path), HEADER)

    def number(text: str) -> float | None:
        return None if text in ("", "None") else float(text)

    table = pa.table({name: pa.array([r[name] for r in rows], pa.string()) if name in TEXT_COLUMNS
                      else pa.array([number(r[name]) for r in rows], pa.float64()) for name in HEADER})
    out = Path(out)
    tmp = out.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, out)
    return out


# ----------------------------------------------------------------------------------------- plots

def plot_sweep(results: str | Path, study: Study, out_dir: str | Path) -> list[Path]:
    """The study's [plot]: each metric against x, one line per group (colour: first group
    parameter, line style: the others). Diverged or failed runs break the line and are marked
    with a cross at their value, clipped to the panel (arrow-less "off scale" at its edge)."""
    if not study.plot:
        return []
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_results(Path(results), HEADER)
    x_name, groups, metrics = study.plot["x"], study.plot.get("group", []), study.plot["metrics"]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(metrics), 1, figsize=(8.5, 2.5 * len(metrics) + 0.8), sharex=True, squeeze=False)
    def rank(g, v):     # grid order first (as written in the study), then alphabetical
        listed = [str(x) for x in study.grid.get(g, [])]
        return (listed.index(v), "") if v in listed else (len(listed), v)

    keys = sorted({tuple(r[g] for g in groups) for r in rows},
                  key=lambda k: [rank(g, v) for g, v in zip(groups, k)])
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    first = list(dict.fromkeys(k[0] for k in keys)) if groups else []
    rest = list(dict.fromkeys(k[1:] for k in keys))
    styles = ("-", "--", ":", "-.")

    def good(r):
        return r["status"] == "ok" and "divergence" not in r["failing"]

    def value(r, metric):
        return float(r[metric]) if r[metric] not in ("", None) else math.nan

    for ax, metric in zip(axes[:, 0], metrics):
        ok = [value(r, metric) for r in rows if good(r) and math.isfinite(value(r, metric))]
        lo, hi = (min(ok + [0.0]), max(ok + [0.0])) if ok else (0.0, 1.0)
        pad = 0.25 * ((hi - lo) or 1.0)
        lo, hi = lo - pad, hi + pad
        for key in keys:
            sel = sorted((r for r in rows if tuple(r[g] for g in groups) == key), key=lambda r: float(r[x_name]))
            colour = colours[first.index(key[0]) % len(colours)] if groups else colours[0]
            style = styles[rest.index(key[1:]) % len(styles)]
            xs = [float(r[x_name]) for r in sel]
            ax.plot(xs, [value(r, metric) if good(r) else math.nan for r in sel], marker="o", ms=3, ls=style,
                    color=colour, label=", ".join(key) if key else None)
            bad = [(x, value(r, metric)) for x, r in zip(xs, sel) if not good(r)]
            ax.plot([x for x, _ in bad], [min(max(v, lo), hi) if math.isfinite(v) else hi for _, v in bad],
                    "x", ms=9, mew=2, color=colour)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylim(lo, hi)
        ax.set_ylabel(metric, fontsize=8)
        ax.grid(True, alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if labels:
        fig.legend(handles, labels, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 0.965), ncol=3,
                   title=", ".join(groups), title_fontsize=7)
    axes[-1, 0].set_xlabel(x_name)
    fig.suptitle(f"{study.name}: crosses = diverged or failed runs (value clipped to the panel)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.7 / (2.5 * len(metrics) + 0.8)))
    path = out / f"{study.name}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]
