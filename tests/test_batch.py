"""cxopt batch: resume after SIGKILL, failed tasks run again once per run, tasks keyed by content
(an edited instance or formulation file runs again), identical grasps on every executor, failures
recorded, Ctrl-C while preparing."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import shutil
import signal
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import pytest

import cxopt.batch
from cxopt.batch import faults, make_executor, pool, run_batch
from cxopt.batch.digest import content_digest
from cxopt.batch.prepare import Forked, prepare
from cxopt.batch.sink import Sink, latest, read_lines
from cxopt.batch.skip import SUPERSEDED, TASK_ERROR, skipped_lines
from cxopt.batch.summary import summarise
from cxopt.batch.tasks import Task, make_tasks
from cxopt.batch.work import (failure_line, install_starts, instance_of, known_starts, starts_key, task_section,
                              worker_id)
from cxopt.cli import main
from cxopt.errors import InputError, ResultFileError
from cxopt.grasp import read_grasps
from cxopt.instance import load_instance, resolve_instance_path
from cxopt.nlp.formulation import load_formulation, resolve_formulation_path
from cxopt.pipeline import Pipeline

INSTANCE = "paper_utah_mit_sphere"
CLI = [sys.executable, "-m", "cxopt"]


def fake_task(task) -> dict:
    """A fast stand-in for run_task (same hook, same line format): verified for even starts."""
    t0 = time.perf_counter()
    faults.inject(task)
    line = failure_line(instance_of(task.source), task, "done", "", 0.0, worker_id())
    line["verification"] = {"passed": task.index % 2 == 0, "max_penetration": 0.0, "reasons": []}
    line["joints"] = {k: v + 0.1 * task.index for k, v in line["joints"].items()}
    line["task"] = task_section(task, "done", time.perf_counter() - t0, worker_id())
    return line


def keys_of(path: Path) -> list[tuple]:
    return [tuple(d["task"][k] for k in ("instance", "formulation", "starts", "seed", "index"))
            for d in read_lines(path)]


# ------------------------------------------------------------------------------ machinery
def test_tasks_have_unique_keys():
    tasks = make_tasks({"a": "a.toml", "b": "b"}, "optimal", 3, 7, {"b": "d1"})
    assert len({t.key for t in tasks}) == 6 and tasks[4].key == ("b", "optimal", 3, 7, "d1", 1)
    assert tasks[0].fields() == {"instance": "a", "formulation": "optimal", "starts": 3, "seed": 7, "digest": "",
                                 "index": 0}


def test_sink_cuts_a_torn_last_line_and_locks(tmp_path):
    path = tmp_path / "b.jsonl"
    good = [{"task": {"instance": "x", "formulation": "f", "starts": 2, "seed": 0, "index": i}} for i in range(2)]
    path.write_text("".join(json.dumps(d) + "\n" for d in good) + '{"task": {"inst')
    with Sink(path) as sink:
        assert sink.done == {("x", "f", 2, 0, None, 0), ("x", "f", 2, 0, None, 1)}     # lines without a digest
        with pytest.raises(InputError, match="another batch"):
            Sink(path).__enter__()
        sink.write({"task": {"instance": "x", "formulation": "f", "starts": 3, "seed": 0, "index": 0}})
    lines = path.read_text().splitlines()
    assert len(lines) == 3 and all(json.loads(s) for s in lines)


def _idle(ready) -> None:
    ready.set()
    time.sleep(60)


def test_a_forked_worker_does_not_keep_the_lock(tmp_path):
    path = tmp_path / "b.jsonl"
    ctx = mp.get_context("fork")
    ready = ctx.Event()
    with Sink(path):
        child = ctx.Process(target=_idle, args=(ready,), daemon=True)
        child.start()                                         # forked while the batch holds the lock
        assert ready.wait(30)
    try:
        with Sink(path):                                      # free once the batch is done, child or not
            pass
    finally:
        child.kill()
        child.join()


def has_starts(task) -> bool:
    return known_starts(task) == ["given"]


@pytest.mark.parametrize("executor", ["spawn", "dask"])
def test_init_hands_the_starts_to_every_worker(executor):
    tasks = make_tasks({INSTANCE: INSTANCE}, "optimal", 4, 0)
    init = partial(install_starts, {starts_key(tasks[0]): ["given"]})
    ex = (pool.ProcessExecutor(2, None, has_starts, start_method="spawn") if executor == "spawn"
          else make_executor("dask", 2, None, None, has_starts))
    assert [out for _, out in ex.run(tasks, init=init)] == [True] * 4


def test_prepare_gives_up_quietly():
    assert prepare([Task("x", "no_such_instance", "optimal", 2, 0, 0)], build=True) == {}


@pytest.mark.parametrize("executor", ["serial", "process", "dask"])
def test_a_failing_or_hanging_task_does_not_stop_the_batch(tmp_path, monkeypatch, executor):
    spec = "raise@1,hang@2" + (",exit@3" if executor == "process" else "")
    monkeypatch.setenv(faults.ENV, spec)
    out = tmp_path / "f.jsonl"
    r = run_batch([INSTANCE], 6, out, executor=executor, workers=2, time_limit=3.0, progress=False, fn=fake_task)
    status = {d["task"]["index"]: d["task"]["status"] for d in read_lines(out)}
    expect = {0: "done", 1: "error", 2: "timeout", 3: "crashed" if executor == "process" else "done",
              4: "done", 5: "done"}
    assert status == expect
    assert r.ran == 6 and r.failed == 3 - (executor != "process")
    assert len(read_grasps(out)) == 6                           # failures are readable grasp records
    bad = next(d for d in read_lines(out) if d["task"]["index"] == 1)
    assert not bad["verification"]["passed"] and "InjectedFault" in bad["verification"]["reasons"][0]
    s = r.instances[0]
    assert (s["attempts"], s["verified"], s["distinct"], s["failed_tasks"]) == (6, 2, 2, r.failed)


def test_steady_rate_counts_only_tasks_a_worker_ran():
    """A failed task's line, written by the main process under another name, finishing last,
    neither opens the steady window late nor counts as a task."""
    from cxopt.batch.bench import steady_rate

    done = [{"worker": w, "finished": f, "status": "done"} for w, f in
            [("a", 1.0), ("b", 2.0), ("a", 3.0), ("b", 4.0), ("a", 5.0), ("b", 6.0)]]
    assert steady_rate(done) == pytest.approx(4 / 4.0)
    failed = {"worker": "tcp://127.0.0.1:1", "finished": 6.5, "status": "failed"}
    assert steady_rate(done + [failed]) == pytest.approx(4 / 4.0)


def test_summary_counts_distinct_grasps():
    inst = instance_of(INSTANCE)
    lines = []
    for t in make_tasks({INSTANCE: INSTANCE}, "optimal", 3, 0):
        ln = failure_line(inst, t, "done", "", 1.0, "w")
        ln["verification"]["passed"] = True
        ln["quality"]["value"] = 0.1 * (t.index + 1)
        ln["contacts"] = [{"link": "thumb_distal" if t.index < 2 else "thumb_medial", "object": "ball"}]
        lines.append(ln)                                          # three copies of one configuration
    (s,) = summarise(lines)
    assert (s["verified"], s["distinct"], s["contact_sets"]) == (3, 1, 2)
    assert s["best_q"] == pytest.approx(0.3) and s["task_time"] == pytest.approx(3.0)   # the best copy stands


def test_a_failed_task_runs_again_once_per_run(tmp_path, monkeypatch):
    """Start 1 raises: each run runs it once more (not until it passes), appending; once the
    cause is gone it is done and never run again. Every reader counts each task once, by its last
    line; ``retry_failed=False`` leaves it alone."""
    out = tmp_path / "r.jsonl"
    run = partial(run_batch, [INSTANCE], 4, out, executor="serial", progress=False, fn=fake_task)
    monkeypatch.setenv(faults.ENV, "raise@1")
    r1 = run()
    assert (r1.ran, r1.failed, r1.retried, r1.skipped) == (4, 1, 0, 0)
    r2 = run()                                                 # the cause is still there: once, then stop
    assert (r2.ran, r2.failed, r2.retried, r2.skipped) == (1, 1, 1, 3)
    assert run(retry_failed=False).ran == 0
    monkeypatch.delenv(faults.ENV)
    before = out.read_bytes()
    r3 = run()                                                 # fixed: the task is done now
    assert (r3.ran, r3.failed, r3.retried, r3.skipped) == (1, 0, 1, 3)
    assert out.read_bytes().startswith(before)                 # append-only
    assert [k[-1] for k in keys_of(out)] == [0, 1, 2, 3, 1, 1]
    assert [d["task"]["status"] for d in latest(read_lines(out))] == ["done"] * 4
    for s in (r3.instances[0], summarise(read_lines(out))[0]):
        assert (s["attempts"], s["failed_tasks"], s["verified"]) == (4, 0, 2)
    r4 = run()
    assert (r4.ran, r4.skipped) == (0, 4) and len(keys_of(out)) == 6
    assert skipped_lines(out) == {1: SUPERSEDED, 4: SUPERSEDED}


def test_skipped_lines_are_task_errors_and_superseded_lines(tmp_path):
    inst = instance_of(INSTANCE)
    t = make_tasks({INSTANCE: INSTANCE}, "optimal", 3, 0)
    lines = [failure_line(inst, t[0], "done", "", 0.0, "w"), failure_line(inst, t[1], "crashed", "x", 0.0, "w"),
             failure_line(inst, t[2], "timeout", "x", 0.0, "w"), failure_line(inst, t[2], "done", "", 0.0, "w")]
    path = tmp_path / "b.jsonl"
    path.write_text("".join(json.dumps(d) + "\n\n" for d in lines))     # blank lines do not count
    assert len(read_grasps(path)) == 4
    assert skipped_lines(path) == {1: TASK_ERROR, 2: SUPERSEDED}
    plain = tmp_path / "g.jsonl"                                 # a grasp file without task sections
    plain.write_text("".join(json.dumps({k: v for k, v in d.items() if k != "task"}) + "\n" for d in lines))
    assert skipped_lines(plain) == {} and skipped_lines(tmp_path / "g.json") == {}


# ------------------------------------------------------------------------------ content digest
def copy_instance(name: str, folder: Path) -> Path:
    """The shipped instance ``name`` (and its meshes folder) copied into ``folder``."""
    src = resolve_instance_path(name)
    folder.mkdir(parents=True)
    if (src.parent / "meshes").is_dir():
        shutil.copytree(src.parent / "meshes", folder / "meshes")
    return Path(shutil.copy(src, folder / src.name))


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def test_the_digest_does_not_depend_on_the_checkout(tmp_path):
    """The same content in two folders (a clone elsewhere) has the shipped files' digest, in
    another process too (no hash randomisation, no path); comments do not count, settings do."""
    form = load_formulation("optimal")
    for name in (INSTANCE, "allegro_mesh"):
        shipped = content_digest(load_instance(name), form)
        copies = [content_digest(load_instance(copy_instance(name, tmp_path / d / name)), form) for d in "ab"]
        assert copies == [shipped, shipped] and len(shipped) == 12
    f = Path(shutil.copy(resolve_formulation_path("optimal"), tmp_path / "f.toml"))
    inst = load_instance(INSTANCE)
    assert content_digest(inst, load_formulation(f)) == content_digest(inst, form)
    code = (f"from cxopt.batch.digest import content_digest as d; from cxopt.instance import load_instance as i; "
            f"from cxopt.nlp.formulation import load_formulation as f; print(d(i({INSTANCE!r}), f('optimal')))")
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                           env={**os.environ, "PYTHONHASHSEED": "123"}, cwd=tmp_path)
    assert other.stdout.strip() == content_digest(inst, form), other.stderr
    edit(f, "# The optimal grasp", "# A comment: not content\n# The optimal grasp")
    assert content_digest(inst, load_formulation(f)) == content_digest(inst, form)
    edit(f, "force = 1e-3", "force = 2e-3")
    assert content_digest(inst, load_formulation(f)) != content_digest(inst, form)
    mesh = tmp_path / "a" / "allegro_mesh"
    before = content_digest(load_instance(mesh / "allegro_mesh.toml"), form)
    with open(mesh / "meshes" / "peanut.obj", "a") as fh:
        fh.write("# edited\n")
    assert content_digest(load_instance(mesh / "allegro_mesh.toml"), form) != before


def fake_run(out: Path, instance: str = INSTANCE, formulation: str = "optimal"):
    return run_batch([instance], 3, out, formulation=formulation, executor="serial", progress=False, fn=fake_task)


def test_an_edited_formulation_file_runs_every_task_again(tmp_path):
    out, form = tmp_path / "b.jsonl", Path(shutil.copy(resolve_formulation_path("optimal"), tmp_path / "f.toml"))
    first = fake_run(out, formulation=str(form))
    assert (first.ran, first.skipped, first.stale) == (3, 0, 0)
    same = fake_run(out, formulation=str(form))                       # unchanged: nothing to do
    assert (same.ran, same.skipped, same.stale) == (0, 3, 0)
    edit(form, "quality = 1.0", "quality = 2.0")                       # a weight, edited in place
    again = fake_run(out, formulation=str(form))
    assert (again.ran, again.skipped, again.stale) == (3, 0, 3)
    assert [s["attempts"] for s in again.instances] == [3]             # this content's lines only
    assert again.instances[0]["digest"] != first.instances[0]["digest"]
    assert [s["attempts"] for s in summarise(read_lines(out))] == [3, 3]   # the file: both contents
    assert skipped_lines(out) == {i: SUPERSEDED for i in range(3)}    # validate tests the new lines
    later = fake_run(out, formulation=str(form))
    assert (later.ran, later.stale) == (0, 0)                          # said once, when they ran


def test_an_edited_instance_file_runs_every_task_again(tmp_path):
    out, inst = tmp_path / "b.jsonl", copy_instance(INSTANCE, tmp_path / "i")
    assert fake_run(out, str(inst)).ran == 3
    edit(inst, "friction = 0.5", "friction = 0.8")
    again = fake_run(out, str(inst))
    assert (again.ran, again.skipped, again.stale) == (3, 0, 3)
    assert fake_run(out, str(inst)).skipped == 3


def test_lines_without_a_digest_are_run_again_and_still_read(tmp_path):
    """Lines of a version before digests match no task (run again, counted as stale); every
    reader still takes them."""
    out = tmp_path / "b.jsonl"
    fake_run(out)
    old = read_lines(out)
    for ln in old:
        del ln["task"]["digest"]
    out.write_text("".join(json.dumps(d) + "\n" for d in old))
    (s,) = summarise(read_lines(out))
    assert s["digest"] is None and s["attempts"] == 3
    r = fake_run(out)
    assert (r.ran, r.skipped, r.stale) == (3, 0, 3) and [s["attempts"] for s in r.instances] == [3]
    assert [s["digest"] for s in summarise(read_lines(out))] == [None, r.instances[0]["digest"]]
    assert skipped_lines(out) == {i: SUPERSEDED for i in range(3)} and len(read_grasps(out)) == 6
    assert fake_run(out).stale == 0 and fake_run(out).ran == 0


def test_cli_says_how_many_earlier_lines_it_did_not_reuse(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cxopt.batch, "run_batch", partial(run_batch, fn=fake_task))
    out, form = tmp_path / "b.jsonl", Path(shutil.copy(resolve_formulation_path("optimal"), tmp_path / "f.toml"))
    argv = ["batch", INSTANCE, "--starts", "3", "-f", str(form), "--executor", "serial", "--out", str(out),
            "--no-progress"]
    assert main(argv) == 0 and main(argv) == 0
    assert capsys.readouterr().err == ""
    edit(form, "max_iter = 100", "max_iter = 120")                     # an Ipopt option
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert captured.err.strip() == (f"cxopt batch: 3 earlier task lines in {out} not reused: other "
                                    "instance/formulation content, or written before content digests")
    assert "0 already in" in captured.out


def test_lines_of_other_starts_seeds_or_instances_are_counted_with_the_field_that_differs(tmp_path):
    """Which lines a rerun reuses is the key's business alone; ``unmatched`` says which earlier
    tasks it has none of and why, on every run while they are in the file."""
    out = tmp_path / "b.jsonl"
    run = partial(run_batch, out=out, executor="serial", progress=False, fn=fake_task)
    first = run([INSTANCE], 3)
    assert (first.ran, first.unmatched) == (3, [])
    fewer = run([INSTANCE], 2)                                          # K = 2: other tasks, none reused
    assert (fewer.ran, fewer.skipped, fewer.stale) == (2, 0, 0)
    assert fewer.unmatched == [{"tasks": 3, "differ": {"starts": [3]}}]
    again = run([INSTANCE], 2)
    assert (again.ran, again.skipped) == (0, 2) and again.unmatched == fewer.unmatched
    other = run(["allegro_sphere"], 2, seed=1)                          # another instance: that alone
    assert other.unmatched == [{"tasks": 5, "differ": {"instance": [INSTANCE]}}]
    both = run([INSTANCE, "allegro_sphere"], 2, seed=1)
    assert (both.ran, both.skipped) == (2, 2)                           # the allegro tasks: reused
    assert both.unmatched == [{"tasks": 3, "differ": {"starts": [3], "seed": [0]}},
                              {"tasks": 2, "differ": {"seed": [0]}}]
    assert run([INSTANCE], 3).unmatched == [{"tasks": 2, "differ": {"starts": [2]}},    # in file order
                                            {"tasks": 2, "differ": {"instance": ["allegro_sphere"]}},
                                            {"tasks": 2, "differ": {"starts": [2], "seed": [1]}}]
    assert [s["attempts"] for s in summarise(read_lines(out))] == [3, 2, 2, 2]          # every line kept


def test_cli_says_which_earlier_tasks_no_task_of_this_run_has_and_why(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cxopt.batch, "run_batch", partial(run_batch, fn=fake_task))
    out = tmp_path / "b.jsonl"

    def argv(k: str, *more: str) -> list[str]:
        return ["batch", INSTANCE, "--starts", k, "--executor", "serial", "--out", str(out), "--no-progress", *more]

    assert main(argv("3")) == 0 and capsys.readouterr().err == ""
    assert main(argv("2")) == 0
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [(f"cxopt batch: 3 earlier tasks in {out} match no task of this run (kept "
                                          "in the file, not reused): other --starts (3) than this run's (2)")]
    assert "2 tasks: 0 already in" in captured.out
    assert main(argv("2", "--seed", "1")) == 0
    assert capsys.readouterr().err.splitlines() == [(
        f"cxopt batch: 5 earlier tasks in {out} match no task of this run (kept in the file, not reused): "
        "3 of other --starts (3) than this run's (2) and other --seed (0) than this run's (1); "
        "2 of other --seed (0) than this run's (1)")]


def _ready_then_sleep(ready) -> None:
    ready.set()
    time.sleep(60)


def test_the_prepare_helper_leaves_ctrl_c_to_the_batch():
    """Ctrl-C reaches the whole process group: the helper ignores it (no traceback of its own),
    and closing the helper ends it."""
    ready = mp.get_context("fork").Event()
    helper = Forked(_ready_then_sleep, ready)
    proc = helper._proc
    try:
        assert ready.wait(30)
        os.kill(proc.pid, signal.SIGINT)
        proc.join(0.5)
        assert proc.is_alive()
    finally:
        helper.close()
    assert not proc.is_alive() and proc.exitcode == -signal.SIGKILL


SLOW_PREPARE = """
import pathlib, sys, time
from cxopt.batch import work
from cxopt.cli import main

def slow(task):
    pathlib.Path(sys.argv[1]).touch()
    time.sleep(60)

work.warm_starts = slow
sys.exit(main(["batch", "paper_utah_mit_sphere", "--starts", "2", "--out", sys.argv[2], "--no-progress"]))
"""


def test_ctrl_c_while_preparing_is_one_line_exit_130(tmp_path):
    marker, out = tmp_path / "preparing", tmp_path / "b.jsonl"
    proc = subprocess.Popen([sys.executable, "-c", SLOW_PREPARE, str(marker), str(out)], start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not marker.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert marker.exists(), proc.communicate()
    time.sleep(0.3)
    os.killpg(proc.pid, signal.SIGINT)                       # Ctrl-C: the whole foreground group
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130 and stdout == ""
    assert "Traceback" not in stderr and stderr.strip().splitlines()[-1] == "cxopt batch: interrupted", stderr
    assert read_lines(out) == []
    time.sleep(0.5)
    with pytest.raises(ProcessLookupError):                  # the helper is gone too
        os.killpg(proc.pid, 0)


# ------------------------------------------------------------------------------ real solves
def test_serial_process_and_dask_give_identical_grasps(tmp_path, monkeypatch):
    """The same grasps whatever the executor, with the warm starts and NLP prepared by the main
    process (inherited by forked workers, or handed to spawned ones) as when a pipeline computes
    its own warm starts."""
    lines = {}
    for ex in ("serial", "process", "dask", "spawn"):
        if ex == "spawn":
            monkeypatch.setattr(pool, "default_start_method", lambda: "spawn")
        out = tmp_path / f"{ex}.jsonl"
        r = run_batch([INSTANCE], 4, out, executor="process" if ex == "spawn" else ex, workers=2, progress=False)
        assert r.ran == 4 and r.failed == 0
        lines[ex] = {d["task"]["index"]: d for d in read_lines(out)}
    own = Pipeline(instance_of(INSTANCE), "optimal", 4, 0)                 # computes its own warm starts
    for i in range(4):
        ref = own.attempt(i).grasp.to_dict()
        for ex in lines:
            other = lines[ex][i]
            assert other["joints"] == ref["joints"] and other["objects"] == ref["objects"], ex
            assert other["quality"] == ref["quality"] and other["verification"] == ref["verification"], ex
    for ex in ("process", "dask", "spawn"):                 # NLP built at most once per worker, never per task
        built = [d["task"]["worker"] for d in lines[ex].values() if d["task"]["setup_time"] is not None]
        assert len(built) == len(set(built))
    assert not any(d["task"]["setup_time"] for d in lines["process"].values())   # forked: built beforehand
    assert len({d["task"]["worker"] for d in lines["spawn"].values() if d["task"]["setup_time"]}) == 2
    assert len({d["task"]["worker"] for d in lines["process"].values()}) == 2


def test_resume_after_sigkill_runs_every_task_once(tmp_path):
    out = tmp_path / "b.jsonl"
    argv = CLI + ["batch", INSTANCE, "--starts", "8", "--workers", "2", "--out", str(out), "--no-progress"]
    env = {**os.environ, faults.ENV: "sleep=0.5@*"}
    proc = subprocess.Popen(argv, env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not out.exists() or len(out.read_bytes().splitlines()) < 2):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)                      # the batch and its workers, mid-batch
    proc.wait()
    first = keys_of(out)
    assert 2 <= len(first) < 8
    with open(out, "ab") as f:                               # as if killed in the middle of a write
        f.write(b'{"schema": "cxopt.grasp/1", "instance": "paper_ut')
    env.pop(faults.ENV)
    summary = tmp_path / "s.json"
    done = subprocess.run(argv + ["--summary", str(summary)], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"{len(first)} already in" in done.stdout
    report = json.loads(summary.read_text())
    assert report["skipped"] == len(first) and report["instances"][0]["attempts"] == 8
    keys = keys_of(out)
    assert sorted(keys) == sorted((INSTANCE, "optimal", 8, 0, i) for i in range(8))    # each exactly once
    assert keys[:len(first)] == first
    assert out.read_bytes().endswith(b"\n") and len(read_grasps(out)) == 8


def test_failed_tasks_run_again_on_the_next_run(tmp_path):
    """Tasks that timed out are run again by the next invocation (same keys: the time limit is
    not part of them), and the summary counts each task once. A bad Ipopt option (the audit's
    case) now stops the batch before any task, so it leaves nothing to rerun."""
    from cxopt.nlp.formulation import resolve_formulation_path

    out, summary = tmp_path / "b.jsonl", tmp_path / "s.json"
    argv = CLI + ["batch", INSTANCE, "--starts", "2", "--workers", "2", "--out", str(out),
                  "--no-progress", "--summary", str(summary)]
    first = subprocess.run(argv + ["--time-limit", "0.001"], capture_output=True, text=True, timeout=300)
    assert first.returncode == 1, first.stderr                # no task of the run finished
    assert "no task of the batch finished" in first.stderr
    assert [d["task"]["status"] for d in read_lines(out)] == ["timeout"] * 2
    again = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert "0 already in" in again.stdout and "2 run now (2 retried, 0 failed)" in again.stdout
    s = json.loads(summary.read_text())["instances"][0]
    assert (s["attempts"], s["failed_tasks"]) == (2, 0) and s["verified"] >= 1
    assert len(read_lines(out)) == 4

    form, other = tmp_path / "f.toml", tmp_path / "c.jsonl"
    form.write_text(resolve_formulation_path("optimal").read_text().replace(
        "[ipopt]\n", "[ipopt]\nnot_an_ipopt_option = 3\n", 1))
    bad = subprocess.run(CLI + ["batch", INSTANCE, "--starts", "2", "--formulation", str(form), "--out", str(other),
                                "--no-progress"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "ipopt.not_an_ipopt_option" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1 and not (other.exists() and other.read_text().strip())


# ------------------------------------------------------------------------------ CLI errors
@pytest.mark.parametrize("argv, what", [
    (["no_such_instance", "--starts", "2"], "no_such_instance"),
    ([INSTANCE, "--starts", "2", "--workers", "0"], "--workers"),
    ([INSTANCE, "--starts", "2", "--workers", "two"], "--workers"),
    ([INSTANCE, "--starts", "2", "--executor", "threads"], "--executor"),
    ([INSTANCE, "--starts", "0"], "--starts"),
    ([INSTANCE, "--starts", "10000000"], "--starts: must be at most 100000"),     # was a MemoryError after 45 s
])
def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, what):
    assert main(["batch", *argv, "--out", str(tmp_path / "o.jsonl")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and what in err


def test_cli_out_must_be_jsonl(tmp_path, capsys):
    assert main(["batch", INSTANCE, "--starts", "2", "--out", str(tmp_path / "o.json")]) == 2
    assert "must end in .jsonl" in capsys.readouterr().err


def test_a_worker_refuses_a_task_whose_files_changed_after_the_batch_started(tmp_path):
    """What a worker reads must have the task's digest: an instance edited mid-batch makes the
    task fail (an error line, run again next time) instead of writing under the old key."""
    from cxopt.batch.work import check_digest

    inst = copy_instance(INSTANCE, tmp_path / "i")
    digest = content_digest(load_instance(inst), load_formulation("optimal"))
    (task,) = make_tasks({"x": str(inst)}, "optimal", 1, 0, {"x": digest})
    check_digest(task, load_instance(inst))                            # unchanged: fine
    edit(inst, "friction = 0.5", "friction = 0.8")
    with pytest.raises(InputError, match="changed after the batch started"):
        check_digest(task, load_instance(inst))


def test_a_run_in_which_every_task_fails_exits_1(tmp_path, monkeypatch, capsys):
    """As cxopt solve without a verified grasp: no task of the batch finished is exit code 1 with
    one stderr line; a run with nothing left to do, or with one task done, is 0."""
    monkeypatch.setattr(cxopt.batch, "run_batch", partial(run_batch, fn=fake_task))
    out = tmp_path / "all_fail.jsonl"
    argv = ["batch", INSTANCE, "--starts", "2", "--executor", "serial", "--out", str(out), "--no-progress"]
    monkeypatch.setenv(faults.ENV, "raise@0,raise@1")
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no task of the batch finished: all 2 failed" in err[0]
    monkeypatch.setenv(faults.ENV, "raise@1")
    assert main(argv) == 0                                     # start 0 done now
    assert main(argv) == 0                                     # start 1 retried and failing: start 0 is done
    assert main(argv + ["--no-retry-failed"]) == 0             # nothing run


@pytest.mark.parametrize("line, says", [
    ("[1, 2]", "line 2: must be a JSON object, got a list"),
    ("5", "line 2: must be a JSON object, got a number"),
    ("null", "line 2: must be a JSON object, got null"),
    ('{"task": [1]}', "line 2: task: must be a JSON object, got a list"),
    ('{"task": {"instance": "i", "formulation": "f", "starts": [1], "seed": 0, "index": 0}}',
     "line 2: task.starts: must be a whole number, got [1]"),
    ('{"task": {"instance": 3, "formulation": "f", "starts": 1, "seed": 0, "index": 0}}',
     "line 2: task.instance: must be a string, got 3"),
    ('{"task": {"instance": "i", "formulation": "f", "starts": 1, "seed": true, "index": 0}}',
     "line 2: task.seed: must be a whole number, got true"),
    ('{"task": {"instance": "i", "formulation": "f", "starts": 1, "seed": 0, "index": -1}}',
     "line 2: task.index: must be >= 0, got -1"),
    ('{"task": {"instance": "i", "formulation": "f", "starts": 1, "seed": 0, "index": 0, "digest": 5}}',
     "line 2: task.digest: must be a string, got 5"),
    ('{"task": {"instance": "i", "formulation": "f", "starts": 1, "seed": 0, "index": 0, "status": "bogus"}}',
     "line 2: task.status: must be one of done, error, timeout, crashed, got 'bogus'"),
    ('{"task": {"instance": "i", "formulation": "f", "starts": 1, "seed": 0, "index": 0, "wall_time": NaN}}',
     "line 2: task.wall_time: must be a finite number >= 0 [s], got nan"),
    ('{"task": {"instance": "i", "formulation": "f", "starts": 1, "seed": 0, "index": 0, "wall_time": -1}}',
     "line 2: task.wall_time: must be a finite number >= 0 [s], got -1"),
    ('{"task": {"instance": "\\ud800", "formulation": "f", "starts": 1, "seed": 0, "index": 0}}',
     "line 2: task.instance: not valid Unicode text"),
    pytest.param('{"a": ' + "[" * 100_000 + "]" * 100_000 + "}", "line 2: nested too deeply", id="nested"),
])
def test_a_line_not_of_a_batch_lines_structure_names_the_file_and_the_line(tmp_path, capsys, line, says):
    """Resuming read such lines as done tasks (a list, a number, null) or raised TypeError (an
    unhashable key): now one line naming the file and the line, exit 2, nothing run."""
    out = tmp_path / "b.jsonl"
    run_batch([INSTANCE], 1, out, executor="serial", progress=False, fn=fake_task)
    out.write_text(out.read_text() + line + "\n")
    with pytest.raises(ResultFileError) as err:
        read_lines(out)
    assert str(out) in str(err.value) and says in str(err.value)
    before = out.read_bytes()
    assert main(["batch", INSTANCE, "--starts", "1", "--executor", "serial", "--out", str(out), "--no-progress"]) == 2
    msg = capsys.readouterr().err.strip().splitlines()
    assert len(msg) == 1 and says in msg[0] and out.read_bytes() == before


def test_an_older_line_without_a_digest_still_reads():
    from cxopt.batch.sink import line_problem

    assert line_problem({"task": {"instance": "i", "formulation": "f", "starts": 2, "seed": 0, "index": 1}}) is None
    assert line_problem({"task": {"instance": "i", "formulation": "f", "starts": 2, "seed": 0, "index": 1,
                                  "digest": None, "status": "timeout"}}) is None
    assert line_problem({"joints": {}}) is None                # not a task's line: left out of the keys


def test_an_out_file_that_is_a_device_is_one_line(tmp_path, capsys):
    """A --out symlinked to a device (/dev/full: its reads never end) is refused before reading."""
    out = tmp_path / "full.jsonl"
    out.symlink_to("/dev/full")
    assert main(["batch", INSTANCE, "--starts", "1", "--executor", "serial", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a regular file" in err[0]
