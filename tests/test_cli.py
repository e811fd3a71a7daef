"""The command line: every command answers --help, unknown commands fail clearly, the demo runs."""

import os
import subprocess
import sys

import pytest
from conftest import BENCHMARKS

from grasp6d import cli
from grasp6d._internal.shipped import OBJECTS_DIR as OBJECTS
from grasp6d.cli import bench

HAS_BENCHMARKS = (BENCHMARKS / "__init__.py").is_file()


def run(*args, timeout=300):
    # the benchmarks of the source checkout beside the tests, wherever the package is installed
    env = {**os.environ, bench.ENV: str(BENCHMARKS)} if HAS_BENCHMARKS else None
    return subprocess.run(
        [sys.executable, "-m", "grasp6d.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
        env=env,
    )


def call(capsys, *args):
    """The command line in this process (a subprocess each costs seconds of imports; the installed
    command itself is run once, by `test_the_installed_command_answers_help`)."""
    capsys.readouterr()
    try:
        rc = cli.main(list(args))
    except SystemExit as e:  # argparse's --help and usage errors
        rc = e.code
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(args, rc, out, err)


@pytest.mark.parametrize(
    "args",
    [[c] for c in cli.COMMANDS if c != "dataset"]
    + [["dataset", "info"]]
    + [["evaluate", e] for e in cli.EVALUATIONS]
    + [["bench", b] for b in cli.BENCHES],
)
def test_every_command_has_help(args, capsys, monkeypatch):
    if args[0] == "bench":
        if not HAS_BENCHMARKS:
            pytest.skip("no source checkout beside the tests: the benchmarks are not installed with the package")
        monkeypatch.setenv(bench.ENV, str(BENCHMARKS))
    r = call(capsys, *args, "--help")
    assert r.returncode == 0, r.stderr
    assert "usage" in r.stdout.lower()


def test_the_installed_command_answers_help():
    r = run("--help")
    assert r.returncode == 0 and "demo" in r.stdout, r.stderr


def test_unknown_commands_fail_clearly(capsys):
    r = call(capsys, "fly")
    assert r.returncode == 2 and "unknown command" in r.stderr
    assert call(capsys, "bench", "nothing").returncode == 2
    assert call(capsys, "evaluate").returncode == 2


def test_demo_refuses_a_missing_mesh_before_any_work(tmp_path, capsys):
    r = call(capsys, "demo", "--out", str(tmp_path / "out"), "--objects", str(OBJECTS / "box.ply"), "cylinder")
    assert r.returncode == 2 and "mesh file not found: cylinder" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()


def test_geometry_demo_writes_its_pictures(tmp_path, capsys):
    r = call(
        capsys,
        "demo",
        "--geometry-only",
        "--out",
        str(tmp_path),
        "--grasps",
        "40",
        "--pictures",
        "2",
        "--objects",
        str(OBJECTS / "box.ply"),
        str(OBJECTS / "torus.ply"),
    )
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["box.png", "torus.png"]
    assert "qualified" in r.stdout


def test_export_refuses_a_missing_run(tmp_path, capsys):
    r = call(
        capsys,
        "export",
        str(tmp_path / "no-run"),
        "--data",
        str(tmp_path),
        "--evaluation",
        str(tmp_path / "e.json"),
        "--out",
        str(tmp_path / "m"),
    )
    assert r.returncode == 2 and "grasp6d export:" in r.stderr
    assert not (tmp_path / "m").exists()


def test_bench_without_a_source_checkout_says_so(monkeypatch, capsys):
    monkeypatch.setattr(bench, "benchmarks_folder", lambda: None)
    assert cli.main(["bench", "sim", "--help"]) == 2
    assert "source checkout" in capsys.readouterr().err
