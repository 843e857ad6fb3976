"""The CLI: version, help, instances, check, and one-line errors with exit code 2."""

from __future__ import annotations

import subprocess
import sys

import pytest

from cxopt import __version__
from cxopt.cli import main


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
