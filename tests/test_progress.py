"""Progress: the studies' callbacks (phases, N/M counts), the terminal display, --quiet and a
non-terminal stderr (nothing drawn), and warnings printed as one line."""

from __future__ import annotations

import io
import re
import warnings

import pytest
from typer.testing import CliRunner

from ddmr.cli import app
from ddmr.commands import progress as cmd_progress
from ddmr.config import load_scenario
from ddmr.sim.inputs import RunInputs
from ddmr.studies import compare as cmp
from ddmr.studies import progress
from ddmr.studies.reproduce.experiments import run_experiments
from ddmr.studies.sweep import plan_from_options, run_sweep

SHORT = "sim.t_final=0.05"  # [s]
ANSI = re.compile(r"\x1b\[[0-9;?]*[a-zA-Z]")


class Recorder:
    """A ``Progress`` that keeps every call."""

    def __init__(self):
        self.calls: list[tuple[str, int, int | None]] = []

    def __call__(self, phase, done=0, total=None):
        self.calls.append((phase, done, total))

    def counts(self, prefix: str) -> list[tuple[int, int | None]]:
        return [(d, t) for p, d, t in self.calls if p.startswith(prefix)]


def _plain(text: str) -> str:
    """Terminal output without colours and cursor moves, one render per line."""
    return ANSI.sub("", text).replace("\r", "\n")


def test_display_draws_phases_with_counts_and_elapsed_time():
    out = io.StringIO()
    with progress.ProgressDisplay(enabled=True, file=out, width=100) as shown:
        shown("compiling [i] x")  # no count; brackets are not markup
        for done in range(4):
            shown("sweep demo: runs", done, 3)
        shown.echo("warning: between the lines")
    lines = _plain(out.getvalue()).splitlines()
    last = [line for line in lines if line.startswith("sweep demo: runs")][-1]
    assert re.search(r" 3/3 0:00:0\d\s*$", last)
    assert any(re.search(r" 1/3 ", line) for line in lines)
    assert any(line.startswith("compiling [i] x") for line in lines)
    assert "warning: between the lines" in lines


def test_disabled_display_and_silent_draw_nothing():
    out = io.StringIO()
    with progress.ProgressDisplay(enabled=True, file=out):
        pass  # no phase: not even a cursor move
    assert out.getvalue() == ""
    with progress.ProgressDisplay(enabled=False, file=out) as shown:
        shown("sweep demo: runs", 1, 3)
    assert out.getvalue() == ""
    with progress.progress_context(False) as report:
        assert report is progress.silent
    recorder = Recorder()
    with progress.progress_context(recorder) as report:
        assert report is recorder


def test_display_follows_stderr_terminal(monkeypatch):
    monkeypatch.setattr(progress, "stderr_is_terminal", lambda: False)
    with cmd_progress.display(quiet=False) as shown:
        assert not shown.enabled
    monkeypatch.setattr(progress, "stderr_is_terminal", lambda: True)
    with cmd_progress.display(quiet=True) as shown:
        assert not shown.enabled


@pytest.mark.parametrize("jobs", [1, 2])
def test_compare_reports_runs_done_of_all(jobs):
    recorder = Recorder()
    scenarios = [load_scenario("thesis-circle", [SHORT]), load_scenario("open-loop-cw", [SHORT])]
    cmp.run_comparison(["thesis", "kanayama+pid"], scenarios, jobs=jobs, progress=recorder)
    counts = recorder.counts("compare: runs of 2 controllers on 2 scenarios")
    assert counts[0] == (0, 4) and counts[-1] == (4, 4)
    assert [d for d, _ in counts] == sorted(d for d, _ in counts)
    if jobs == 1:  # in this process: one call per run
        assert [d for d, _ in counts] == [0, 1, 2, 3, 4]


def test_compare_compiles_new_loops_in_a_phase_of_their_own(monkeypatch):
    monkeypatch.setattr(RunInputs, "compile_estimate", lambda self, lanes=1: 5.0)
    recorder = Recorder()
    cmp.run_comparison(["thesis", "kanayama+pid"], [load_scenario("thesis-circle", [SHORT])],
                       jobs=1, progress=recorder)
    phases = [p for p, _, _ in recorder.calls]
    compiles = [p for p in phases if p.startswith("compiling")]
    assert compiles == [f"compiling the simulation loop for {n} (first use on this machine)"
                        for n in ("thesis", "kanayama+pid")]
    assert phases.index(compiles[-1]) < phases.index(next(p for p in phases
                                                          if p.startswith("compare")))


def test_reproduce_experiments_report_each_run():
    recorder = Recorder()
    run_experiments(("forward", "cw"), progress=recorder)
    assert recorder.counts("simulating the experiments") == [(0, 2), (1, 2), (2, 2)]


def test_sweep_reports_compile_then_runs_then_summary(tmp_path, monkeypatch):
    monkeypatch.setattr(RunInputs, "compile_estimate", lambda self, lanes=1: 5.0)
    plan = plan_from_options(load_scenario("thesis-circle", [SHORT]), runs=5, seed=0,
                             vary=["initial.x=-0.1:0.1"], grid=(), chunk_size=2, mode="exact")
    recorder = Recorder()
    run_sweep(plan, tmp_path / "s", workers=1, progress=recorder, figures=False)
    phases = list(dict.fromkeys(p for p, _, _ in recorder.calls))
    assert phases == ["compiling the simulation loop for thesis-gftsm+gftsmc-qr (first use on "
                      "this machine)", "sweep thesis-circle: runs",
                      "sweep thesis-circle: writing runs.parquet and the summary"]
    assert recorder.counts("sweep thesis-circle: runs") == [(0, 5), (2, 5), (4, 5), (5, 5)]
    again = Recorder()  # resumed: nothing left to compute, nothing compiled
    run_sweep(plan, tmp_path / "s", workers=1, progress=again, figures=False)
    assert again.counts("sweep thesis-circle: runs") == [(5, 5)]
    assert not again.counts("compiling")


COMPARE = ["compare", "--controllers", "thesis,kanayama+pid", "--scenario", "thesis-circle",
           "--set", SHORT, "--jobs", "1", "--no-figures"]


@pytest.mark.parametrize("args, drawn", [
    (COMPARE, True),
    (COMPARE + ["--quiet"], False),
    (["sweep", "thesis-circle", "--runs", "3", "--set", SHORT, "--workers", "1"], True),
    (["sweep", "thesis-circle", "--runs", "3", "--set", SHORT, "--workers", "1", "-q"], False),
    (["sweep", "thesis-circle", "--runs", "3", "--set", SHORT, "--workers", "1",
      "--no-progress"], False),
])
def test_cli_draws_progress_on_a_terminal_unless_quiet(args, drawn, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(progress, "stderr_is_terminal", lambda: True)
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    stderr = _plain(result.stderr)
    if drawn:
        total = 2 if args[0] == "compare" else 3
        assert re.search(rf" {total}/{total} \d:\d\d:\d\d", stderr), stderr
    else:
        assert stderr == ""
    assert "wrote " in result.stdout


def test_cli_draws_nothing_when_stderr_is_not_a_terminal(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(progress, "stderr_is_terminal", lambda: False)
    result = CliRunner().invoke(app, COMPARE)
    assert result.exit_code == 0, result.output
    assert result.stderr == ""
    assert result.stdout.splitlines()[-1].startswith("2 runs in ")


@pytest.mark.parametrize("quiet", [False, True])
def test_run_shows_a_first_compile_as_a_phase(quiet, tmp_path, monkeypatch):
    monkeypatch.setattr(progress, "stderr_is_terminal", lambda: True)
    monkeypatch.setattr(RunInputs, "compile_estimate", lambda self, lanes=1: 15.0)
    args = ["run", "--set", SHORT, "--no-figures", "--out", str(tmp_path)]
    result = CliRunner().invoke(app, args + (["--quiet"] if quiet else []))
    assert result.exit_code == 0, result.output
    stderr = " ".join(_plain(result.stderr).split())  # the notice wraps on 80 columns
    for words in ("compiling the simulation loop for", "thesis-gftsm+gftsmc-qr (first use on",
                  "this machine, about 15 s; later runs start at once)"):
        assert (words in stderr) is not quiet
    assert quiet is (result.stderr == "")


def test_warnings_are_one_line_with_category_and_place(capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = cmd_progress.show_warning
        warnings.warn("Data has no\n positive values", UserWarning)
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert re.fullmatch(r"warning: Data has no positive values \(UserWarning, "
                        r"tests/test_progress\.py:\d+\)\n", err)
