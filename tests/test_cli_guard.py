"""The guarded entry: every failure is one line; exit 2 for bad input, 1 for a bug, never a traceback."""

import importlib
import signal
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import meshstaple.cli.run
from meshstaple.cli import COMMANDS, build_parser, main

STANDARD = Path(__file__).resolve().parents[1] / "configs" / "standard_staple.yaml"


def one_line(capsys):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def fail_with(exc):
    def command(args):
        raise exc

    return command


@pytest.fixture
def broken_run(monkeypatch):
    def use(exc):
        monkeypatch.setattr(meshstaple.cli.run, "run", fail_with(exc))
    return use


@pytest.mark.parametrize("exc", [ValueError("x" * 10000), MemoryError(), RecursionError("deep"),
                                 ZeroDivisionError("float division by zero")])
def test_a_bug_is_one_line_with_how_to_report_it(broken_run, capsys, exc):
    broken_run(exc)
    assert main(["run", str(STANDARD)]) == 1
    line = one_line(capsys)
    assert line.startswith(f"meshstaple: internal error: {type(exc).__name__}")
    assert "please report it" in line and "--debug" in line and len(line) < 400


def test_debug_prints_the_traceback(broken_run, capsys):
    broken_run(ValueError("boom"))
    assert main(["--debug", "run", str(STANDARD)]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "ValueError: boom" in err
    assert main(["run", str(STANDARD), "--debug"]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_a_file_system_error_names_the_file(broken_run, capsys):
    broken_run(IsADirectoryError(21, "Is a directory", "out/"))
    assert main(["run", str(STANDARD)]) == 2
    assert one_line(capsys) == "meshstaple: error: out/: Is a directory"


def test_a_long_file_path_keeps_its_start_and_its_file_name(tmp_path, capsys):
    deep = tmp_path.joinpath(*["a_rather_long_folder_name"] * 6)
    deep.mkdir(parents=True)
    path = deep / "my_config.yaml"
    path.write_text("")
    assert main(["run", str(path)]) == 2
    line = one_line(capsys)
    key = line[len("meshstaple: error: "):].split(": ")[0]
    assert len(key) < len(str(path)) and key.startswith(str(tmp_path)[:20]) and key.endswith("my_config.yaml")
    assert line.endswith("the config file is empty")


@pytest.mark.parametrize("argv,rule", [
    ([], "the following arguments are required: COMMAND; see 'meshstaple --help'"),
    (["bogus"], "invalid choice: 'bogus'"),
    (["run"], "the following arguments are required: config; see 'meshstaple run --help'"),
    (["export", str(STANDARD), "-o", "a.stl", "--segments", "many"], "argument --segments: invalid int value"),
    (["sweep", str(STANDARD), "--workers", "2", "--dask-local", "2", "--scheduler", "x"], "not allowed with"),
])
def test_argparse_errors_are_one_line(capsys, argv, rule):
    assert main(argv) == 2
    line = one_line(capsys)
    assert line.startswith("meshstaple: error: ") and rule in line


@pytest.mark.parametrize("flag,value,rule", [
    ("--segments", "2000", "--segments: must be <= 256"),
    ("--copies", "100000", "--copies: must be <= 1000"),
    ("--copies", "0", "--copies: must be >= 1"),
    ("--scale", "nan", "--scale: must be finite"),
    ("--scale", "-1", "--scale: must be positive"),
])
def test_export_limits_before_any_mesh_is_built(tmp_path, capsys, flag, value, rule):
    assert main(["export", str(STANDARD), "-o", str(tmp_path / "a.stl"), flag, value]) == 2
    assert rule in one_line(capsys)
    assert not (tmp_path / "a.stl").exists()


def test_copies_times_triangles_is_capped(tmp_path, capsys):
    argv = ["export", str(STANDARD), "-o", str(tmp_path / "a.stl"), "--segments", "256", "--copies", "1000"]
    assert main(argv) == 2
    assert "--copies: 1000 copies at 256 segments would hold" in one_line(capsys)


def test_mesh_engine_segments_are_capped_before_meshing(capsys):
    assert main(["run", str(STANDARD), "--set", "sampling.backend=mesh", "--set", "sampling.segments=1000"]) == 2
    assert "sampling.segments: must be <= 256" in one_line(capsys)


def test_workers_are_capped(capsys):
    assert main(["sweep", str(STANDARD), "--workers", "100000"]) == 2
    assert "--workers: must be <= 1024" in one_line(capsys)


def test_warnings_are_dropped_when_the_command_fails(monkeypatch, capsys):
    from meshstaple.errors import InputError

    def command(args):
        warnings.warn("divide by zero", RuntimeWarning)
        raise InputError("particle.file", "flat")

    monkeypatch.setattr(meshstaple.cli.run, "run", command)
    assert main(["run", str(STANDARD)]) == 2
    assert one_line(capsys) == "meshstaple: error: particle.file: flat"


def test_warnings_of_a_successful_command_are_one_line_each(monkeypatch, capsys):
    def command(args):
        for _ in range(3):
            warnings.warn("grazing approach\nstopped early", RuntimeWarning)
        return 0

    monkeypatch.setattr(meshstaple.cli.run, "run", command)
    assert main(["run", str(STANDARD)]) == 0
    assert one_line(capsys) == "meshstaple: warning: RuntimeWarning: grazing approach stopped early"


def test_every_command_registers_from_its_own_module():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert tuple(sub.choices) == COMMANDS


def test_no_traceback_in_a_real_process(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("particle:\n  kind: mesh\n  file: /dev/null\n")
    proc = subprocess.run([sys.executable, "-m", "meshstaple.cli", "run", str(bad)], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "particle.file" in proc.stderr


ARGV = {"export": [str(STANDARD), "-o", "x.stl"], "show": [str(STANDARD), "-o", "x.png"],
        "results": ["x.sqlite"], "plot": ["x.sqlite", "-o", "figures"]}
KEPT = "meshstaple: interrupted; finished results are kept"
NOTHING = "meshstaple: interrupted; nothing was written (sweep, optimize and pickup keep finished results)"
LEFT = {"sweep": KEPT, "optimize": KEPT, "pickup": KEPT,
        "plot": "meshstaple: interrupted; the figures drawn before it are written"}


@pytest.mark.parametrize("command", COMMANDS)
def test_ctrl_c_says_what_the_command_kept(monkeypatch, capsys, command):
    module = importlib.import_module(f"meshstaple.cli.{command}")
    monkeypatch.setattr(module, command, fail_with(KeyboardInterrupt()))
    assert main([command, *ARGV.get(command, [str(STANDARD)])]) == 130
    assert one_line(capsys) == LEFT.get(command, NOTHING)


def _as_from_a_terminal():
    # a job started in the background by a non-interactive shell inherits SIGINT ignored;
    # a terminal's Ctrl-C reaches a process whose SIGINT has its default action
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_during_a_real_run_says_nothing_was_written(tmp_path):
    # the run's model gets a real SIGINT once it starts, as a Ctrl-C mid-run would
    script = ("import os, signal, sys\n"
              "import meshstaple.model.pipeline as pipeline\n"
              "from meshstaple.cli import main\n"
              "pipeline.run_config = lambda *a, **k: os.kill(os.getpid(), signal.SIGINT)\n"
              "sys.exit(main(sys.argv[1:]))\n")
    out = tmp_path / "run.json"
    proc = subprocess.run([sys.executable, "-c", script, "run", str(STANDARD), "--json", str(out)],
                          capture_output=True, text=True, preexec_fn=_as_from_a_terminal, timeout=120)
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr.strip().splitlines() == [NOTHING]
    assert not out.exists()


_ENTRY = ("import atexit, sys\n"
          "import meshstaple.cli as cli\n"
          "def main():\n"
          "    atexit.register(lambda: open(sys.argv[1], 'w').write('ran'))\n"
          "    sys.stdout.write('unflushed table')  # no newline: still in the buffer when main returns\n"
          "    return 3\n"
          "cli.main = main\n"
          "cli.entry()\n")


def test_the_command_ends_without_teardown_but_keeps_its_output_exit_code_and_exit_handlers(tmp_path):
    mark = tmp_path / "atexit"
    proc = subprocess.run([sys.executable, "-c", _ENTRY, str(mark)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3, proc.stderr
    assert proc.stdout == "unflushed table" and proc.stderr == ""
    assert mark.read_text() == "ran"


def test_the_command_waits_for_a_thread_that_is_not_a_daemon(monkeypatch):
    import threading

    import meshstaple.cli as cli

    release = threading.Event()
    worker = threading.Thread(target=release.wait)
    monkeypatch.setattr(cli, "main", lambda: (worker.start(), 4)[1])
    try:
        with pytest.raises(SystemExit) as exit_:  # the usual exit, which joins the thread; not os._exit
            cli.entry()
    finally:
        release.set()
        worker.join()
    assert exit_.value.code == 4


def test_a_real_command_prints_its_table_and_exits_0(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "meshstaple", "run", str(STANDARD), "--set", "model.outputs=[v_ex]",
                           "--set", "sampling.samples=2000"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("meshstaple ") and lines[-1].strip().startswith("v_ex: ")  # the whole table
