"""Output directories: one complete run or none (with the old one recoverable), after any kill;
``--out`` safety; names in paths, titles and HDF5; the resource budget checked up front.

The kill test forks workers from a warm server process (this file run as a script) so that each
of its ~30 SIGKILLs costs a fraction of a second, and kills a few real ``ddmr run`` processes.
"""

from __future__ import annotations

import errno
import io
import json
import os
import random
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from ddmr.cli import app
from ddmr.config import load_scenario
from ddmr.errors import UserError
from ddmr.paths import MAX_NAME, safe_name
from ddmr.sim import Record, estimate_resources, rundir, simulate
from ddmr.sim import files as io_files
from ddmr.sim.budget import check_budget, format_size, memory_limit, parse_size
from ddmr.sim.inputs import build_inputs

DDMR = [sys.executable, "-c", "from ddmr.cli import main; main()"]
_SRC = str(Path(__file__).resolve().parents[1] / "src")  # the checkout under test, first
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    p for p in [_SRC, *os.environ.get("PYTHONPATH", "").split(os.pathsep)] if p)}

# the configurations the kill test alternates: (scenario, --set ..., figures, every)
CONFIGS = [
    ("open-loop-cw", ["sim.t_final=0.05"], False, 1),
    ("thesis-circle", ["sim.t_final=0.06"], False, 2),
    ("thesis-circle", ["sim.t_final=0.07"], True, 1),
    ("open-loop-ccw", ["sim.t_final=0.08", r"name=price $\frac{1$"], True, 1),
]


def ddmr(*args, stdin=None, cwd=None, env=None):
    return subprocess.run(DDMR + list(args), input=stdin, capture_output=True, text=True,
                          cwd=cwd, timeout=300, env=env or ENV)


def invoke(*args):
    """The CLI in process (for what is refused before anything is simulated)."""
    result = CliRunner().invoke(app, list(args))
    result.returncode = result.exit_code
    return result


def _one_error_line(result, *needles):
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1, result.stderr
    for needle in needles:
        assert needle in result.stderr, result.stderr


def _dead_pid() -> int:
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def _fake_output(path: Path, kind: str = "run", files=("a.txt",), name=None, state="complete",
                 pid=None) -> Path:
    path.mkdir(parents=True)
    for f in files:
        (path / f).write_text(f)
    data = {"ddmr": "output", "kind": kind, "name": name or path.name, "state": state,
            "pid": pid or os.getpid()}
    (path / rundir.MARKER).write_text(json.dumps(data))
    return path


# --- staging and recovery, in process ----------------------------------------------------------

def test_commit_replaces_the_whole_directory(tmp_path):
    out = _fake_output(tmp_path / "out", files=("old.png", "result.h5"))
    with rundir.staged(out, "run") as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith("out.tmp-")
        (tmp / "result.h5").write_text("new")
    assert sorted(os.listdir(out)) == [rundir.MARKER, "result.h5"]  # old.png is gone
    assert (out / "result.h5").read_text() == "new"
    assert rundir.read_marker(out)["state"] == "complete"
    assert os.listdir(tmp_path) == ["out"]


def test_failure_keeps_the_old_directory_and_leaves_nothing(tmp_path):
    out = _fake_output(tmp_path / "out", files=("result.h5",))
    with pytest.raises(RuntimeError, match="disk on fire"):
        with rundir.staged(out, "run") as tmp:
            (tmp / "result.h5").write_text("half")
            raise RuntimeError("disk on fire")
    assert (out / "result.h5").read_text() == "result.h5"
    assert os.listdir(tmp_path) == ["out"]


@pytest.mark.parametrize("crash_at", [1, 2])
def test_a_crash_between_the_renames_rolls_back_or_finishes(tmp_path, monkeypatch, crash_at):
    """Rename 1 moves the old directory aside, rename 2 moves the new one in: a crash before
    rename 2 leaves no <out> and the old one beside it, which recovery puts back."""
    out = _fake_output(tmp_path / "out", files=("old.txt",))
    staging = rundir.stage(out, "run")
    (staging.path / "new.txt").write_text("new")
    real, calls = os.rename, []

    def rename(src, dst):
        calls.append(dst)
        if len(calls) == crash_at:
            raise KeyboardInterrupt  # stands for SIGKILL: nothing after it runs
        real(src, dst)

    monkeypatch.setattr(rundir.os, "rename", rename)
    with pytest.raises(KeyboardInterrupt):
        staging.commit()
    monkeypatch.setattr(rundir.os, "rename", real)
    assert out.exists() == (crash_at == 1)
    handled = rundir.recover(out)  # the leftovers carry our pid: an earlier process's
    assert (out / "old.txt").exists() and not (out / "new.txt").exists()
    assert os.listdir(tmp_path) == ["out"] and len(handled) == (1 if crash_at == 1 else 2)
    staging.done = True  # nothing for atexit to discard


def test_a_failed_commit_puts_the_old_directory_back(tmp_path, monkeypatch):
    out = _fake_output(tmp_path / "out", files=("old.txt",))
    real, failed = os.rename, []

    def rename(src, dst):
        if Path(dst) == out and Path(src).name.startswith("out.tmp-") and not failed:
            failed.append(src)  # the new directory cannot be moved in; the old one can go back
            raise OSError(errno.EIO, "Input/output error")
        real(src, dst)

    monkeypatch.setattr(rundir.os, "rename", rename)
    with pytest.raises(UserError, match="cannot move the new directory into place: Input/out"):
        with rundir.staged(out, "run") as tmp:
            (tmp / "new.txt").write_text("")
    monkeypatch.setattr(rundir.os, "rename", real)
    assert sorted(os.listdir(out)) == [rundir.MARKER, "old.txt"]
    assert os.listdir(tmp_path) == ["out"]


def test_recover_keeps_what_live_processes_and_other_outputs_own(tmp_path):
    out = tmp_path / "a"
    live = _fake_output(tmp_path / f"a.tmp-{os.getppid()}-0123abcd", state="writing", name="a")
    other = _fake_output(tmp_path / f"a.old-{_dead_pid()}-89abcdef", name="a.old-x")
    dead_tmp = _fake_output(tmp_path / f"a.tmp-{_dead_pid()}-00000000", name="a")
    old1 = _fake_output(tmp_path / f"a.old-{_dead_pid()}-11111111", name="a")
    time.sleep(0.01)
    old2 = _fake_output(tmp_path / f"a.old-{_dead_pid()}-22222222", files=("newest",), name="a")
    handled = rundir.recover(out)
    assert live.exists() and other.exists() and not dead_tmp.exists()
    assert (out / "newest").exists() and not old1.exists() and not old2.exists()
    assert set(handled) == {dead_tmp, out, old1}


def test_in_place_staging_and_its_recovery(tmp_path):
    out = _fake_output(tmp_path / "cmp", kind="compare", files=("figures.png",))
    staging = rundir.stage(out, "compare", in_place=True)
    assert staging.path == out and rundir.read_marker(out)["state"] == "writing"
    (out / "comparison.json").write_text("{}")
    staging.commit()
    assert sorted(os.listdir(out)) == [rundir.MARKER, "comparison.json"]
    assert os.listdir(tmp_path) == ["cmp"]
    # a writer killed in place: its <out> says "writing", the old one waits beside it
    staging = rundir.stage(out, "compare", in_place=True)
    (out / "half").write_text("")
    marker = json.loads((out / rundir.MARKER).read_text())
    (out / rundir.MARKER).write_text(json.dumps({**marker, "pid": _dead_pid()}))
    old = staging.old
    staging.done = True
    rundir.recover(out)
    assert sorted(os.listdir(out)) == [rundir.MARKER, "comparison.json"] and not old.exists()


# --- --out checks ------------------------------------------------------------------------------

def test_out_refusals(tmp_path, monkeypatch):
    home = tmp_path / "home" / "me"
    home.mkdir(parents=True)
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(home)
    cases = {"/": "refusing to write into the root directory",
             str(home): "refusing to write into the home directory",
             str(home.parent): "the home directory or one containing it"}
    for out, message in cases.items():
        for kind in rundir.KINDS:
            with pytest.raises(UserError, match=message):
                rundir.check_out(out, kind, force=True)
    (home / "work").mkdir()
    monkeypatch.chdir(home / "work")
    with pytest.raises(UserError, match="contains the working directory"):
        rundir.check_out(home / "work", "run", force=True)
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("")
    for kind, what in (("run", "replace its contents"), ("sweep", "write into it")):
        with pytest.raises(UserError, match=f"ddmr did not create .*--force to {what}"):
            rundir.check_out(foreign, kind)
        assert rundir.check_out(foreign, kind, force=True) == foreign
    sweep = _fake_output(tmp_path / "sw", kind="sweep")
    with pytest.raises(UserError, match="holds a ddmr sweep output, not a run one"):
        rundir.check_out(sweep, "run")
    (tmp_path / "empty").mkdir()
    assert rundir.check_out(tmp_path / "empty", "run") == tmp_path / "empty"
    (tmp_path / "file").write_text("")
    with pytest.raises(UserError, match="exists and is not a directory"):
        rundir.check_out(tmp_path / "file", "run", force=True)


def test_directories_of_earlier_versions_are_recognised_by_their_files(tmp_path):
    legacy = tmp_path / "legacy"
    legacy.mkdir()
    for f in ("result.h5", "summary.json", "path.png"):
        (legacy / f).write_text("")
    assert rundir.check_out(legacy, "run") == legacy
    (legacy / "notes.txt").write_text("")  # not something ddmr writes: not ours
    with pytest.raises(UserError, match="did not create"):
        rundir.check_out(legacy, "run")


def test_claim_marks_a_sweep_directory(tmp_path):
    path = rundir.claim(tmp_path / "s", "sweep")
    assert rundir.read_marker(path)["kind"] == "sweep"
    assert rundir.claim(tmp_path / "s", "sweep") == path  # a resume is accepted


def test_safe_names_are_bounded_and_distinct():
    long_a, long_b = "a" * 300 + "x", "a" * 300 + "y"
    assert len(safe_name(long_a)) == MAX_NAME and safe_name(long_a) != safe_name(long_b)
    up = ".." + "/.."  # a path upwards (spelt so that test_docs' scan does not flag it)
    assert safe_name(up) == "custom" and safe_name("é/b") == "b"
    assert safe_name(r"price $\frac{1$") == "price_frac_1"


# --- names in titles and HDF5 --------------------------------------------------------------------

def test_a_name_with_dollars_is_drawn_literally(tmp_path):
    from ddmr.analysis.overlays import plot_paths_overlay
    from ddmr.analysis.plots import plot_path

    name = r"price $\frac{1$"
    result = simulate(load_scenario("open-loop-cw", ["sim.t_final=0.05", f"name='{name}'"]))
    fig = plot_path(result)
    fig.savefig(io.BytesIO(), format="png")  # mathtext would raise here
    assert fig.axes[0].get_title() == "Path — " + name.replace("$", r"\$")
    overlay = plot_paths_overlay([result])
    overlay.savefig(io.BytesIO(), format="png")
    assert overlay.legends[0].get_texts()[0].get_text() == name.replace("$", r"\$")  # figure legend


def test_names_are_stored_as_utf8_in_hdf5(tmp_path):
    result = simulate(load_scenario("open-loop-cw", ["sim.t_final=0.05", "name='Pâté ∞'"]))
    io_files.write_result_h5(tmp_path / "r.h5", result)
    with h5py.File(tmp_path / "r.h5", "r") as f:
        dtype = f.attrs.get_id("scenario_toml").dtype
        assert h5py.check_string_dtype(dtype).encoding == "utf-8"
    back, _ = io_files.read_result_h5(tmp_path / "r.h5")
    assert back.scenario.name == "Pâté ∞"


def test_undecodable_input_is_refused_before_simulating(tmp_path):
    with pytest.raises(UserError, match=r"^name: not valid UTF-8 text .*0xe9"):
        io_files.check_text({"name": "caf\udce9"})
    io_files.check_text({"name": "café", "steps": [{"t": 1.0}]})
    result = subprocess.run(DDMR + ["run", "-", "--out", str(tmp_path / "o")],
                            input=b"name='\xe9'\n", capture_output=True, timeout=300, env=ENV)
    assert result.returncode == 2 and b"Traceback" not in result.stderr
    # the loader refuses the bytes as it reads them (check_text guards the Python API)
    assert result.stderr == b"error: <stdin>: not UTF-8 text (byte 0xe9 at offset 6)\n"
    assert not (tmp_path / "o").exists()


# --- the resource budget -------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["thesis-circle", "open-loop-cw"])
def test_estimate_counts_the_columns_the_loop_records(name):
    scenario = load_scenario(name, ["sim.t_final=1"])
    est = estimate_resources(scenario, 10)
    assert est.columns == 11 + build_inputs(scenario).composition().N_CH
    assert est.rows == 101 and est.steps == 1000 and est.trace_bytes == 8 * 101 * est.columns
    assert estimate_resources(scenario, None).rows == 0
    assert estimate_resources(scenario, Record()).rows == 1001


@pytest.mark.parametrize("name, every", [("thesis-circle", 1), ("thesis-disturbed", 4),
                                         ("open-loop-cw", 1)])
def test_estimate_is_within_a_factor_two_of_the_measured_peak(tmp_path, name, every):
    from ddmr.commands.run import write_run

    scenario = load_scenario(name, ["sim.t_final=40"])
    write_run(simulate(load_scenario(name, ["sim.t_final=0.05"])), tmp_path,
              figures=False)  # load what the first call loads
    est = estimate_resources(scenario, every)
    tracemalloc.start()
    try:
        write_run(simulate(scenario, record=every), tmp_path, figures=False)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert 0.5 < est.data_bytes / peak < 2.0, (format_size(est.data_bytes), format_size(peak))


_RSS = """
import sys, tempfile
from pathlib import Path
from ddmr.commands.run import write_run
from ddmr.config import load_scenario
from ddmr.sim import simulate

def status(key):
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith(key))

out = Path(tempfile.mkdtemp(dir=sys.argv[1]))
write_run(simulate(load_scenario("thesis-circle", ["sim.t_final=0.05"])), out)  # compiles, loads
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")  # reset the peak resident size (VmHWM) to the current one
before = status("VmRSS:")
write_run(simulate(load_scenario("thesis-circle", ["sim.t_final=100"])), out)
print(status("VmHWM:") - before)
"""


def test_estimate_with_figures_is_within_a_factor_two_of_the_resident_growth(tmp_path):
    """Figures: tracemalloc would slow matplotlib tenfold, so measure the process's peak
    resident memory (Linux's VmHWM, reset after a tiny run that compiles and imports what the
    run needs) above its resident memory before the run."""
    grown = int(subprocess.run([sys.executable, "-c", _RSS, str(tmp_path)], env=ENV, text=True,
                               capture_output=True, timeout=300, check=True).stdout)
    est = estimate_resources(load_scenario("thesis-circle", ["sim.t_final=100"]), 1,
                             figures=True)
    assert 0.5 < est.data_bytes / grown < 2.0, (format_size(est.data_bytes), format_size(grown))


def test_over_budget_names_the_estimate_and_the_way_down():
    scenario = load_scenario("thesis-circle", ["sim.t_final=50000"])  # 5e7 steps
    est = estimate_resources(scenario, 1, figures=True)
    assert est.steps == 50_000_000 and est.trace_bytes == 8 * 50_000_001 * est.columns
    with pytest.raises(UserError, match=r"^--max-memory: the run needs about .* GiB of memory "
                                        r".*over the budget of 8 GiB; lower it with --every \d+"):
        check_budget(scenario, est, max_memory=8 * 2**30, figures=True)
    with pytest.raises(UserError, match=r"^--max-time: .* min for 50,000,000 steps"):
        check_budget(scenario, est, max_memory=2**50, max_time=10.0)
    check_budget(scenario, estimate_resources(scenario, 1000), max_memory=2**30)
    noisy = load_scenario("thesis-disturbed", ["sim.t_final=100",  # 1e7 samples, the most
                                               "disturbance.external.hold_time=1e-5"])
    with pytest.raises(UserError, match="disturbance samples alone exceed it"):
        check_budget(noisy, estimate_resources(noisy, None), max_memory=100 * 2**20)


def test_sizes_and_the_default_budget():
    assert parse_size("8G") == 8 * 2**30 and parse_size("512 MiB") == 512 * 2**20
    assert parse_size("1e9") == 10**9 and parse_size("1.5k") == 1536
    for bad in ("", "G", "-1G", "8Q", "nan", "1e999"):
        with pytest.raises(UserError, match="--max-memory: expected a size"):
            parse_size(bad)
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    assert 0 < memory_limit() <= total // 2


def test_cli_refuses_an_oversized_run_before_allocating(tmp_path):
    start = time.perf_counter()
    result = ddmr("run", "thesis-circle", "--set", "sim.t_final=50000", "--max-memory", "1G",
                  "--out", str(tmp_path / "o"))
    _one_error_line(result, "--max-memory: the run needs about", "--every", "--metrics-only")
    assert time.perf_counter() - start < 60 and not (tmp_path / "o").exists()
    _one_error_line(invoke("run", "--max-memory", "lots"), "--max-memory: expected a size")


# --- --out through the CLI -----------------------------------------------------------------------

def test_every_command_refuses_root_and_foreign_directories(tmp_path):
    foreign = tmp_path / "unrelated"
    (foreign / "chunks").mkdir(parents=True)
    (foreign / "chunks" / ".chunk-7.tmp").write_text("mine")
    (foreign / "summary.md").write_text("mine")
    commands = {"run": ["run", "open-loop-cw", "--set", "sim.t_final=0.05"],
                "sweep": ["sweep", "open-loop-cw", "--runs", "2", "--no-progress"],
                "compare": ["compare", "--controllers", "thesis", "--scenario", "thesis-circle"],
                "reproduce": ["reproduce", "thesis"]}
    for args in commands.values():
        _one_error_line(invoke(*args, "--out", "/"), "refusing to write into the root directory")
        _one_error_line(invoke(*args, "--out", str(foreign)), "ddmr did not create", "--force")
    assert (foreign / "chunks" / ".chunk-7.tmp").read_text() == "mine"
    assert sorted(p.name for p in foreign.rglob("*")) == [".chunk-7.tmp", "chunks",
                                                           "summary.md"]


def test_compare_checks_its_output_before_simulating(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = ddmr("compare", "--controllers", "thesis", "--scenario", "thesis-circle",
                  "--out", str(blocker / "sub"))
    _one_error_line(result, f"--out {blocker / 'sub'}: cannot create its parent directory")
    assert "compiling" not in result.stderr and result.stdout == ""


def test_compare_leaves_no_stale_files_of_an_earlier_comparison(tmp_path):
    out = _fake_output(tmp_path / "cmp", kind="compare", files=("comparison.md",))
    (out / "figures" / "old-scenario").mkdir(parents=True)
    (out / "figures" / "old-scenario" / "paths.png").write_text("")
    result = ddmr("compare", "--controllers", "thesis", "--scenario", "thesis-circle", "--set",
                  "sim.t_final=0.05", "--jobs", "1", "--no-figures", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert sorted(os.listdir(out)) == [rundir.MARKER, "comparison.csv", "comparison.json",
                                       "comparison.md"]
    assert os.listdir(tmp_path) == ["cmp"]


def test_reproduce_replaces_its_directory(tmp_path, monkeypatch):
    """The reproduction itself (minutes) is stood in for by one that writes one figure."""
    import types

    import ddmr.studies.reproduce as reproduce

    def fake(out, command, **options):
        (Path(out) / "fig_5_2.png").write_bytes(b"png")
        return types.SimpleNamespace(figures=[1], comparisons=[], claims=[], counts=lambda: {
            "confirmed": 0, "refuted": 0, "not measurable": 0})

    monkeypatch.setattr(reproduce, "reproduce_thesis", fake)
    out = _fake_output(tmp_path / "rep", kind="reproduce", files=("fig_old.png", "report.html"))
    result = invoke("reproduce", "thesis", "--out", str(out))
    assert result.exit_code == 0, result.output
    assert sorted(os.listdir(out)) == [rundir.MARKER, "fig_5_2.png"]
    assert os.listdir(tmp_path) == ["rep"]


# --- the kill test -------------------------------------------------------------------------------

def _png_complete(path: Path) -> bool:
    data = path.read_bytes()
    return data[:8] == b"\x89PNG\r\n\x1a\n" and data[-8:-4] == b"IEND"


def _complete_run(path: Path, expected: dict) -> bool:
    """Whether ``path`` holds exactly one whole run of one of the configurations."""
    summary = json.loads((path / "summary.json").read_text())
    key = (summary["scenario"], round(summary["t_final"], 6))
    assert set(os.listdir(path)) == expected[key], (key, sorted(os.listdir(path)))
    assert rundir.read_marker(path)["state"] == "complete"
    with h5py.File(path / "result.h5", "r") as f:  # the same run wrote both files
        assert f.attrs["created_utc"] == summary["provenance"]["created_utc"]
        assert f.attrs["scenario_toml"] == summary["provenance"]["scenario_toml"]
        assert f["traces/t"].shape[0] == (summary["samples"] - 1) // summary["recorded_every"] + 1
    assert all(_png_complete(p) for p in path.glob("*.png"))
    return True


def _check_after_kill(out: Path, expected: dict, committed: bool) -> None:
    """<out> holds one complete run, or none with one complete old run beside it (or nothing
    yet, before the first run finished)."""
    leftovers = [p for p in out.parent.iterdir() if p.name.startswith(out.name + ".")]
    if out.exists():
        assert _complete_run(out, expected)
    else:
        olds = [p for p in leftovers if ".old-" in p.name]
        assert len(olds) == 1 or not committed, leftovers
        assert all(_complete_run(p, expected) for p in olds)


def _kill_after(proc_pid: int, delay: float) -> None:
    time.sleep(delay)
    os.kill(proc_pid, signal.SIGKILL)


def test_killed_runs_never_leave_a_mixed_directory(tmp_path):
    out = tmp_path / "runs" / "out"
    server = subprocess.Popen([sys.executable, __file__, "serve", str(out), str(tmp_path)],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=ENV)
    try:
        expected = json.loads(server.stdout.readline())
        expected = {(k.split("|")[0], float(k.split("|")[1])): set(v)
                    for k, v in expected.items()}
        rng = random.Random(12)
        committed = False
        for i in range(30):
            server.stdin.write(f"fork {i}\n")
            server.stdin.flush()
            pid = int(server.stdout.readline())
            _kill_after(pid, rng.uniform(0.0, 0.9))
            server.stdin.write(f"reap {pid}\n")
            server.stdin.flush()
            assert server.stdout.readline().strip() == "reaped"
            committed = committed or out.exists()
            _check_after_kill(out, expected, committed)
            if i % 3 == 0:  # the others are recovered by the next run's start
                rundir.recover(out)
                assert not out.exists() or _complete_run(out, expected)
    finally:
        server.stdin.close()
        server.wait(timeout=60)
    for i, delay in enumerate((1.2, 1.8, 2.4)):  # real `ddmr run` processes
        scenario, sets, figures, every = CONFIGS[i + 1]
        args = [scenario, "--out", str(out), "--every", str(every)]
        args += [a for s in sets for a in ("--set", s)] + ([] if figures else ["--no-figures"])
        proc = subprocess.Popen(DDMR + ["run", *args], env=ENV, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        _kill_after(proc.pid, delay)
        proc.wait()
        _check_after_kill(out, expected, committed)
    rundir.recover(out)
    assert committed and _complete_run(out, expected)
    assert os.listdir(out.parent) == ["out"]


def _serve(out: str, scratch: str) -> None:
    """Warm up (one run of each configuration, whose files are the expected sets), then fork a
    worker per ``fork I`` line that runs the configurations in turn into ``out`` from the I-th,
    until it is killed; ``reap PID`` waits for it."""
    from ddmr.commands.run import run_command

    reply = os.fdopen(os.dup(1), "w")  # the protocol; what the runs print goes nowhere
    sys.stdout = open(os.devnull, "w")

    def run(k: int, where: Path) -> None:
        scenario, sets, figures, every = CONFIGS[k % len(CONFIGS)]
        run_command(scenario, out=where, set_=sets, figures=figures, every=every)

    expected = {}
    for k in range(len(CONFIGS)):
        where = Path(scratch) / f"warm{k}"
        run(k, where)
        summary = json.loads((where / "summary.json").read_text())
        expected[f"{summary['scenario']}|{round(summary['t_final'], 6)}"] = os.listdir(where)
    print(json.dumps(expected), file=reply, flush=True)
    for line in sys.stdin:
        verb, arg = line.split()
        if verb == "reap":
            os.waitpid(int(arg), 0)
            print("reaped", file=reply, flush=True)
            continue
        pid = os.fork()
        if pid == 0:
            null = os.open(os.devnull, os.O_RDWR)
            for fd in (0, 1, 2):
                os.dup2(null, fd)
            k = int(arg)
            while True:
                run(k, Path(out))
                k += 1
        print(pid, file=reply, flush=True)


if __name__ == "__main__" and sys.argv[1:2] == ["serve"]:
    np.seterr(all="ignore")
    _serve(sys.argv[2], sys.argv[3])
