"""The CLI: version, help, instances, check, and one-line errors with exit code 2."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cxopt import __version__
from cxopt.cli import main

GRASPS = Path(__file__).resolve().parents[1] / "results" / "physics" / "solver_paper_utah_mit_sphere.jsonl"


def _fail_on_load_instance(monkeypatch):
    """Every binding of ``load_instance`` fails the test ("work started"); the modules that bind
    it at import are imported first, so none keeps the failing stand-in after the test."""
    import importlib

    import cxopt.instance

    for name in ("cxopt.cli.solve", "cxopt.pipeline.run", "cxopt.compare.study", "cxopt.pipeline.bench"):
        importlib.import_module(name)
    real = cxopt.instance.load_instance
    for mod in list(sys.modules.values()):
        if getattr(mod, "__name__", "").startswith("cxopt") and getattr(mod, "load_instance", None) is real:
            monkeypatch.setattr(mod, "load_instance", lambda *a, **k: pytest.fail("work started"))

def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and __version__ in capsys.readouterr().out


def test_help_lists_subcommands(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for cmd in ("instances", "check"):
        assert cmd in out


def test_instances_table(capsys):
    assert main(["instances"]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("utah_mit_box "))
    assert " 22 " in row and " 10 " in row


def test_check_shipped(capsys):
    assert main(["check", "paper_utah_mit_sphere"]) == 0
    assert "CX-space dimension 4" in capsys.readouterr().out


def test_check_bad_file_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nhand = "allegro"\n[[payloads]]\nshape = "sphere"\nradius = -1\nposition = [0,0,0]\n')
    assert main(["check", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "payloads[0].radius" in err[0] and str(bad) in err[0]


def test_no_traceback_in_a_real_process(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("this is = = not toml")
    r = subprocess.run([sys.executable, "-m", "cxopt", "check", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_solve_lists_contacts_by_payload_when_there_are_several():
    from types import SimpleNamespace

    from cxopt.cli.solve import _contact_links
    from cxopt.instance import load_instance

    c = lambda link, obj: SimpleNamespace(link=link, object=obj)   # noqa: E731
    g = SimpleNamespace(contacts=[c("link_3.0_tip", "ball_a"), c("link_7.0", "ball_b"), c("link_15.0_tip", "ball_a")])
    assert _contact_links(g, load_instance("allegro_two_spheres")) == \
        "ball_a: link_3.0_tip, link_15.0_tip; ball_b: link_7.0"
    one = SimpleNamespace(contacts=[c("link_3.0_tip", "ball"), c("link_15.0_tip", "ball")])
    assert _contact_links(one, load_instance("allegro_sphere")) == "link_3.0_tip, link_15.0_tip"


# ------------------------------------------------------------------------------ output paths
def _grasp_file(tmp_path):
    from cxopt.configuration import Configuration
    from cxopt.grasp import make_grasp, write_grasps
    from cxopt.instance import load_instance

    inst = load_instance("paper_utah_mit_sphere")
    g = make_grasp(Configuration.nominal(inst), [], {"measure": "q1", "value": 0.0}, {"passed": False}, {})
    return write_grasps(tmp_path / "g.jsonl", [g])


def _bad_outputs(tmp_path):
    """(path, what the one line says) of outputs no command can write; creates a file and a folder."""
    (tmp_path / "a_file").write_text("x")
    for suffix in (".json", ".jsonl", ".png"):
        (tmp_path / f"a_folder{suffix}").mkdir()
    return [("/proc/cxopt_test/{name}", "cannot write in /proc"),
            (str(tmp_path / "a_file" / "{name}"), "is a file, not a folder"),
            (str(tmp_path / "a_folder{suffix}"), "is a folder, not a file"),
            (str(tmp_path / ("a" * 300 + "{suffix}")), "File name too long"),      # was OSError from is_dir()
            ("", "must not be empty")]                                            # solve wrote nothing


@pytest.mark.parametrize("command, flag, suffix", [
    (["solve", "--starts", "1"], "--out", ".json"),
    (["validate", "{grasps}"], "--out", ".json"),
    (["validate", "{grasps}"], "--figure", ".png"),
    (["show", "{grasps}"], "--out", ".png"),
    (["grid", "paper_utah_mit_sphere", "--no-figures"], "--out", ".json"),
    (["batch", "paper_utah_mit_sphere", "--starts", "1"], "--out", ".jsonl"),
])
def test_unwritable_output_is_one_line_exit_2_before_any_work(tmp_path, capsys, monkeypatch, command, flag, suffix):
    """An output path in /proc, under a file, or that is a folder: one line naming the path and
    the flag, exit 2, before any instance is loaded; nothing left behind (no ``.tmp`` file)."""
    grasps = _grasp_file(tmp_path)
    _fail_on_load_instance(monkeypatch)
    for template, says in _bad_outputs(tmp_path):
        path = template.format(name=f"x{suffix}", suffix=suffix)
        argv = [a.format(grasps=grasps) for a in command] + [flag, path]
        if command[0] == "batch" and flag != "--out":
            argv += ["--out", str(tmp_path / "b.jsonl")]
        before = sorted(p.name for p in tmp_path.iterdir())
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and path in err[0] and flag in err[0] and says in err[0], err
        assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.parametrize("argv, flag, suffixes", [
    (["solve", "--out", "x.txt"], "--out", ".json or .jsonl"),
    (["grid", "paper_utah_mit_sphere", "--out", "x.txt"], "--out", ".json or .jsonl"),
    (["validate", "{grasps}", "--out", "x.txt"], "--out", ".json"),
    (["validate", "{grasps}", "--figure", "x.pdf"], "--figure", ".png"),
    (["show", "{grasps}", "--out", "x.jpg"], "--out", ".png"),
    (["batch", "paper_utah_mit_sphere", "--starts", "1", "--out", "x.json"], "--out", ".jsonl"),
    (["batch", "paper_utah_mit_sphere", "--starts", "1", "--out", "x.jsonl", "--summary", "s.txt"],
     "--summary", ".json"),
])
def test_output_suffix_is_checked_by_every_command(tmp_path, capsys, monkeypatch, argv, flag, suffixes):
    monkeypatch.chdir(tmp_path)
    grasps = _grasp_file(tmp_path)
    assert main([a.format(grasps=grasps) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{flag}: must end in {suffixes}" in err[0]


def test_compare_output_folder_is_checked_before_any_work(tmp_path, capsys, monkeypatch):
    _fail_on_load_instance(monkeypatch)
    (tmp_path / "a_file").write_text("x")
    for out, says in (("/proc/cxopt_test", "cannot write in /proc"), (tmp_path / "a_file", "is a file, not a folder")):
        assert main(["compare", "paper_utah_mit_sphere", "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and str(out) in err[0] and says in err[0]


def test_folders_and_inputs_no_file_can_have_are_one_line_exit_2(tmp_path, capsys, monkeypatch):
    """A path component too long for the system (or a NUL byte) on the command line, for an
    output folder or an input file: one line naming the path, exit 2 (was ``OSError``)."""
    long = str(tmp_path / ("a" * 300))
    grasps = _grasp_file(tmp_path)
    for argv, says in ((["grid", "paper_utah_mit_sphere", "--figures", long], f"{long}: --figures: File name too long"),
                       (["compare", "paper_utah_mit_sphere", "--out", long], f"{long}: --out: File name too long"),
                       (["check", long + ".toml"], f"{long}.toml: File name too long"),
                       (["check", long], f"{long}: File name too long"),
                       (["validate", long + ".json"], f"{long}.json: File name too long"),
                       (["show", long + ".json", "--out", str(tmp_path / "p.png")], f"{long}.json: File name too long"),
                       (["solve", "-f", long], f"{long}: File name too long"),
                       (["solve", "-f", long + ".toml"], f"{long}.toml: File name too long"),
                       (["validate", str(grasps), "--out", "x\x00.json"], "x\\x00.json: --out: a path cannot hold a NUL")):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"cxopt {argv[0]}: error: ") and says in err[0], err


def test_validate_refuses_to_write_its_results_over_an_input(tmp_path, capsys, monkeypatch):
    """``cxopt validate G.json --out G.json`` overwrote the grasps it tested with its results."""
    from cxopt.grasp import read_grasps, write_grasps

    path = write_grasps(tmp_path / "g.json", read_grasps(_grasp_file(tmp_path)))
    before = path.read_text()
    (tmp_path / "link.json").symlink_to(path)
    monkeypatch.chdir(tmp_path)
    for out in (path, "g.json", "sub/../g.json", "link.json"):
        assert main(["validate", str(path), "--out", str(out), "--quiet"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err == [f"cxopt validate: error: {out}: --out: is the grasp file {path} to test: the results "
                       "would overwrite it"]
    assert path.read_text() == before


def test_an_os_error_about_a_file_no_check_caught_is_one_line_exit_2(capsys, monkeypatch):
    """The safety net: an ``OSError`` with a file name is ``<file>: <reason>``, exit 2."""
    import errno

    import cxopt.cli.check

    def fail(*_):
        raise OSError(errno.ENAMETOOLONG, "File name too long", "/tmp/x\x00y")

    monkeypatch.setattr(cxopt.cli.check, "load_instance", fail)
    assert main(["check", "paper_utah_mit_sphere"]) == 2
    assert capsys.readouterr().err.splitlines() == ["cxopt check: error: /tmp/x\\x00y: File name too long"]


def test_show_bounds_a_slices_resolution_before_reading_the_grasps(tmp_path, capsys):
    """--resolution 100000 tried to allocate 74 GiB: at most the grid's default cell budget."""
    from cxopt.viz.slice_data import MAX_RESOLUTION

    assert MAX_RESOLUTION ** 2 <= 20_000_000 < (MAX_RESOLUTION + 1) ** 2
    for n in (2, MAX_RESOLUTION + 1, 100000):
        argv = ["show", str(tmp_path / "none.json"), "--out", str(tmp_path / "s.png"), "--slice", "a", "b",
                "--resolution", str(n)]
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"--resolution: must be from 3 to {MAX_RESOLUTION}" in err[0] and f"got {n}" in err[0]


def test_a_bad_jit_limit_in_the_environment_is_one_line_exit_2(monkeypatch):
    from cxopt.environment import positive_int
    from cxopt.errors import InputError

    for text in ("abc", "0", "-5", "1.5"):
        monkeypatch.setenv("CXOPT_X", text)
        with pytest.raises(InputError) as err:
            positive_int("CXOPT_X", 7)
        assert err.value.path == "CXOPT_X" and repr(text) in err.value.problem
    monkeypatch.setenv("CXOPT_X", " 12 ")
    assert positive_int("CXOPT_X", 7) == 12
    monkeypatch.delenv("CXOPT_X")
    assert positive_int("CXOPT_X", 7) == 7
    r = subprocess.run([sys.executable, "-m", "cxopt", "instances"], capture_output=True, text=True,
                       env={**os.environ, "CXOPT_JIT_MAX_INSTRUCTIONS": "abc"})
    assert r.returncode == 2 and r.stderr.splitlines() == [
        "cxopt: error: CXOPT_JIT_MAX_INSTRUCTIONS: must be a whole number >= 1, got 'abc'"]


def test_output_checks_create_nothing(tmp_path):
    from cxopt.cli.outputs import check_file, check_folder

    assert check_file(tmp_path / "new" / "deeper" / "g.json", "--out", (".json",)) == tmp_path / "new/deeper/g.json"
    assert check_folder(tmp_path / "figs", "--figures") == tmp_path / "figs"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", [["solve", "--starts", "1"], ["compare", "paper_utah_mit_sphere", "--out", "{out}"],
                                     ["batch", "paper_utah_mit_sphere", "--starts", "1", "--out", "{out}.jsonl"]])
def test_bad_ipopt_option_is_one_line_naming_file_and_key(tmp_path, capsys, command):
    """An invalid [ipopt] option (here tol = -1) stops solve, compare and batch before any
    work: one line naming the formulation file and ipopt.tol, exit 2, no output written."""
    form = tmp_path / "f.toml"
    form.write_text("[ipopt]\ntol = -1\n")
    out = tmp_path / "out"
    assert main([a.format(out=out) for a in command] + ["--formulation", str(form)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{form}: ipopt.tol: -1 is not a valid setting" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.toml"]


def test_every_reader_of_a_binary_grasp_file_says_so_in_one_line(tmp_path, capsys):
    from cxopt.sim.trace import main as trace_main

    bad = tmp_path / "bin.json"
    bad.write_bytes(bytes(range(256)) * 4)
    for run in (lambda: main(["validate", str(bad)]), lambda: main(["show", str(bad), "--out", str(tmp_path / "s.png")]),
                lambda: trace_main([str(bad)])):
        assert run() == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"{bad}: not UTF-8 text" in err[0]


@pytest.mark.parametrize("mutate, key", [
    (lambda d: d["objects"].append(dict(d["objects"][0])), "objects[1].name"),
    (lambda d: d["contacts"][0].update(normal=[0, 0, 0]), "contacts[0].normal"),
    (lambda d: d["verification"].update(passed="false"), "verification.passed"),
])
def test_every_reader_of_a_grasp_file_names_its_bad_key_in_one_line(tmp_path, capsys, mutate, key):
    """validate, show and trace read a grasp file with the same reader: the same one line
    (the file, the key), exit code 2, before any simulation or picture."""
    from cxopt.grasp import read_grasps
    from cxopt.sim.trace import main as trace_main

    (d,) = [json.loads(ln) for ln in GRASPS.read_text().splitlines()[:1]]
    mutate(d)
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps(d) + "\n")
    read_grasps(GRASPS)                                 # the committed file itself reads
    for run in (lambda: main(["validate", str(bad), "--quiet"]),
                lambda: main(["show", str(bad), "--out", str(tmp_path / "s.png")]), lambda: trace_main([str(bad)])):
        assert run() == 2
        out = capsys.readouterr()
        err = out.err.strip().splitlines()
        assert out.out == "" and len(err) == 1 and f"{bad}: line 1: {key}:" in err[0]
    assert not (tmp_path / "s.png").exists()


def test_validate_and_show_agree_on_a_file_without_grasps(tmp_path, capsys):
    empty = tmp_path / "empty.jsonl"
    empty.write_text("")
    for argv in (["validate", str(empty)], ["show", str(empty), "--out", str(tmp_path / "s.png")]):
        assert main(argv) == 2
        out = capsys.readouterr()
        assert out.out == "" and out.err.strip().splitlines() == [f"cxopt {argv[0]}: error: {empty}: no grasps in the file"]


@pytest.mark.parametrize("x, scale, digits, text", [(-1e-7, 1e3, 1, "0.0"), (-0.0, 1, 2, "0.00"), (-4e-4, 1e3, 1, "-0.4"),
                                                    (2e-5, 1e3, 1, "0.0"), (None, 1, 1, "-"), (float("nan"), 1, 1, "-")])
def test_validate_never_prints_minus_zero(x, scale, digits, text):
    from cxopt.cli.validate import _fmt

    assert _fmt(x, scale, digits) == text


def test_a_closed_stdout_is_no_traceback():
    """``cxopt instances | head -0``: the reader goes away before cxopt writes."""
    p = subprocess.Popen([sys.executable, "-m", "cxopt", "instances"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 1 and "Traceback" not in err and "Error" not in err


def test_check_a_frozen_payload_inside_the_palm_is_one_line_exit_2(tmp_path, capsys):
    from cxopt.instance import load_instance

    text = load_instance("paper_utah_mit_sphere").path.read_text()
    bad = tmp_path / "in_palm.toml"
    bad.write_text(text.replace("position = [0.05, 0.0, 0.05]", "position = [0.058, 0.0, -0.06]"))
    assert main(["check", str(bad)]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert captured.out == "" and len(err) == 1
    assert str(bad) in err[0] and "payloads[0].position" in err[0] and "26.0 mm inside link palm" in err[0]
    free = tmp_path / "free.toml"
    free.write_text(bad.read_text().replace("-0.06]", '-0.06]\nfree = ["z"]\nposition_lower = [0, 0, -0.07]\n'
                                                       'position_upper = [0, 0, -0.05]'))
    assert main(["check", str(free)]) == 0
    captured = capsys.readouterr()
    assert captured.out.endswith("ok\n") and captured.err.startswith("cxopt check: warning: ")


def test_check_warns_of_a_size_in_millimetres_before_its_other_findings(tmp_path, capsys):
    """A warning, exit code 0 (a free ball: overlapping the palm is a warning too); with the
    ball frozen the overlap is an error (exit 2), and the size warning comes first to explain it."""
    from cxopt.instance import load_instance

    text = load_instance("utah_mit_sphere").path.read_text()
    assert "radius = 0.03\n" in text
    big = tmp_path / "big.toml"
    big.write_text(text.replace("radius = 0.03\n", "radius = 30\n"))
    assert main(["check", str(big)]) == 0
    captured = capsys.readouterr()
    err = captured.err.splitlines()
    assert captured.out.endswith("ok\n") and len(err) == 2
    assert err[0].startswith(f"cxopt check: warning: {big}: payloads[0].radius: payload ball reaches 30 m")
    assert err[0].endswith("sizes are in metres") and "payloads[0].position" in err[1]
    frozen = tmp_path / "frozen.toml"
    paper = load_instance("paper_utah_mit_sphere").path.read_text()
    frozen.write_text(paper.replace("radius = 0.03\n", "radius = 30\n"))
    assert main(["check", str(frozen)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "payloads[0].radius" in err[0] and err[1].startswith("cxopt check: error: ")


def test_solve_says_what_check_says_before_solving(tmp_path, capsys):
    """``cxopt solve`` on an instance ``cxopt check`` rejects: the same one line, exit 2, no
    solve; a size in millimetres: the same warning first."""
    from cxopt.instance import load_instance

    paper = load_instance("paper_utah_mit_sphere").path.read_text()
    bad = tmp_path / "in_palm.toml"
    bad.write_text(paper.replace("position = [0.05, 0.0, 0.05]", "position = [0.058, 0.0, -0.06]"))
    assert main(["solve", str(bad), "--starts", "1"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and len(captured.err.strip().splitlines()) == 1
    assert "payloads[0].position" in captured.err and "inside link palm" in captured.err
    frozen = tmp_path / "frozen.toml"
    frozen.write_text(paper.replace("radius = 0.03\n", "radius = 30\n"))
    assert main(["solve", str(frozen), "--starts", "1"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(f"cxopt solve: warning: {frozen}: payloads[0].radius") and len(err) == 2


def test_solve_of_a_payload_out_of_reach_warns_and_says_what_it_did_not_write(tmp_path, capsys):
    """A ball 0.5 m away: ``check``'s out-of-reach warning first, no start, no empty table, exit
    1, and the ``--out`` file is named as not written (none is)."""
    from cxopt.instance import load_instance

    far = tmp_path / "far.toml"
    far.write_text(load_instance("paper_utah_mit_sphere").path.read_text()
                   .replace("position = [0.05, 0.0, 0.05]", "position = [0.5, 0.0, 0.05]"))
    out = tmp_path / "g.json"
    assert main(["solve", str(far), "--starts", "2", "--out", str(out)]) == 1
    captured = capsys.readouterr()
    (err,) = captured.err.splitlines()
    assert err.startswith(f"cxopt solve: warning: {far}: payloads[0].position: payload ball stays at least ")
    assert "0 starts (of 2 asked: the warm starter found no sample near contact)" in captured.out
    assert "start  status" not in captured.out           # no table of attempts
    assert captured.out.rstrip().endswith(f"; nothing written to {out}") and not out.exists()


@pytest.mark.parametrize("argv, says", [
    (["solve", "--starts", "two"], "cxopt solve: error: argument --starts/-k: invalid int value: 'two'"),
    (["show", "g.jsonl", "--out", "g.png", "--index", "x"], "cxopt show: error: argument --index"),
    (["validate"], "cxopt validate: error: the following arguments are required: results"),
    (["show", "g.jsonl"], "cxopt show: error: the following arguments are required: --out"),
    (["trace"], "cxopt: error: argument COMMAND: invalid choice: 'trace'"),
    (["--bogus"], "cxopt: error: unrecognized arguments: --bogus"),
    (["solve", "--bogus"], "cxopt solve: error: unrecognized arguments: --bogus (see cxopt solve --help)"),
    (["grid", "paper_utah_mit_sphere", "--bogus", "x"], "cxopt grid: error: unrecognized arguments: --bogus x"),
    (["batch", "paper_utah_mit_sphere", "--starts", "2"], "cxopt batch: error: the following arguments are "
                                                          "required: --out/-o"),
    (["grid", "paper_utah_mit_sphere", "--sets"], "cxopt grid: error: argument --sets: expected one argument"),
])
def test_a_bad_command_line_is_one_line_exit_2(capsys, argv, says):
    """argparse's errors, of cxopt and of every subcommand (one parser class): one line, no usage block."""
    with pytest.raises(SystemExit) as e:
        main(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2 and len(err.strip().splitlines()) == 1 and says in err and "usage:" not in err


def test_a_bad_command_line_in_a_real_process_is_one_line():
    r = subprocess.run([sys.executable, "-m", "cxopt", "solve", "--starts", "two"], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_help_still_shows_the_usage(capsys):
    with pytest.raises(SystemExit) as e:
        main(["solve", "--help"])
    assert e.value.code == 0 and capsys.readouterr().out.startswith("usage: cxopt solve")


def test_solve_starts_has_the_batch_bound(capsys):
    assert main(["solve", "--starts", "100001"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["cxopt solve: error: --starts: must be at most 100000, got 100001"]


def test_a_tools_help_describes_it_with_its_docstrings_whole_first_paragraph():
    """``python -m cxopt.…`` tools: the first paragraph joined, Sphinx roles and literals unwrapped
    (the docstring's first line alone stopped mid-sentence)."""
    from cxopt.cli.parser import doc_summary

    doc = """Two ``cxopt validate --out`` files side by side (e.g. started at the grasp
    and approached from it; :func:`~cxopt.sim.versus.main`).

    More text."""
    assert doc_summary(doc) == ("Two cxopt validate --out files side by side (e.g. started at the grasp "
                                "and approached from it; cxopt.sim.versus.main).")
    assert doc_summary(None) == ""
