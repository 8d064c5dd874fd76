"""``vbc tune``: a third-party modality tuned through the ``vbc_tunables`` hook, studies shared
by several processes (journal file, SQLite, PostgreSQL when ``VBC_TEST_PG_URL`` is set), the
best configuration written as a ``--config`` TOML, the report, and the validation split refused.

The toy modality's objective is instant (six "clips" scored from the parameters alone), so the
tests measure the tuning machinery, not a decoder.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import tomllib
import uuid
from pathlib import Path

import pytest

optuna = pytest.importorskip("optuna")

from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from vbc_core.interfaces import ClipScore  # noqa: E402
from vbc_core.tune import best_possible, score  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

TOY = '''
"""A toy modality with a tunable decoder: clip i reads right when |x - 0.3| < 0.1 (i + 1),
and a message is read wrongly on every clip when x > 0.8."""
import os
import time

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import ClipScore, ModalitySpec, TunableParameter, TuningSpec

DEFAULTS = {"x": 0.3, "n": 2, "mode": "a"}
CLIPS = 6


def evaluate(config, split, clips=None, **_):
    c = {**DEFAULTS, **config}
    total = CLIPS if not clips else min(clips, CLIPS)
    for i in range(total):
        time.sleep(float(os.environ.get("TOY_CLIP_SECONDS", "0")))
        yield ClipScore(f"clip{i}", abs(c["x"] - 0.3) < 0.1 * (i + 1), int(c["x"] > 0.8), total)


def bench(quick=False, config=None, split="dev", **_):
    return {"config": {**DEFAULTS, **(config or {})}, "split": split}


@hookimpl
def vbc_modalities():
    return [ModalitySpec("toy", "a toy", decoder_defaults=dict(DEFAULTS), bench=bench),
            # its default decoder has other parameters: the tuned one is chosen by an option
            ModalitySpec("toyold", "a toy", decoder_defaults={"tables": {}}, bench=bench)]


@hookimpl
def vbc_tunables():
    return [TuningSpec("toy", (TunableParameter("x", 0.0, 1.0), TunableParameter("n", 1, 4),
                               TunableParameter("mode", choices=("a", "b"))),
                       evaluate=evaluate),
            TuningSpec("toyold", (TunableParameter("x", 0.0, 1.0),), evaluate=evaluate,
                       decoder_defaults=dict(DEFAULTS), decoder="--decoder old")]
'''


@pytest.fixture()
def toy_env(tmp_path):
    """An environment whose ``vbc`` finds the toy plugin through an entry point."""
    site = tmp_path / "site"
    (site / "vbc_toytune-0.1.dist-info").mkdir(parents=True)
    (site / "vbc_toytune.py").write_text(textwrap.dedent(TOY))
    (site / "vbc_toytune-0.1.dist-info" / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: vbc-toytune\nVersion: 0.1\n")
    (site / "vbc_toytune-0.1.dist-info" / "entry_points.txt").write_text(
        "[vbc]\ntoytune = vbc_toytune\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), str(ROOT), str(ROOT / "plugins")])
    env.pop("VBC_DISABLE_PLUGIN_AUTOLOAD", None)
    return env


def vbc(env, *args, check=True):
    proc = subprocess.run([sys.executable, "-m", "vbc_core.cli", *args], env=env,
                          capture_output=True, text=True, timeout=300)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def start(env, *args):
    return subprocess.Popen([sys.executable, "-m", "vbc_core.cli", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def trials_of(storage, study):
    from vbc_core.tune import open_storage

    return optuna.load_study(study_name=study, storage=open_storage(storage)).get_trials()


def assert_whole(trials, n):
    """``n`` trials numbered 0..n-1, each finished once, the defaults exactly once."""
    assert sorted(t.number for t in trials) == list(range(n))
    assert all(t.state.is_finished() for t in trials)
    assert all(t.state.name in ("COMPLETE", "PRUNED") for t in trials)
    assert sum(bool(t.user_attrs.get("defaults")) for t in trials) == 1


clip_scores = st.lists(st.builds(
    ClipScore, st.just("c"), st.booleans(), st.integers(0, 3), st.just(0),
    st.floats(0.0, 1.0)), min_size=1, max_size=30)


@given(clip_scores, st.data())
def test_the_pruning_bound_is_never_below_a_final_score(results, data):
    k = data.draw(st.integers(0, len(results)))
    penalty = data.draw(st.floats(0.0, 10.0))
    final = score(results, len(results), penalty)
    assert best_possible(results[:k], len(results), penalty) >= final - 1e-9
    perfect = results[:k] + [ClipScore("p", True, 0, 0, 1.0)] * (len(results) - k)
    assert best_possible(results[:k], len(results), penalty) == pytest.approx(
        score(perfect, len(results), penalty))


@given(clip_scores)
def test_precision_only_breaks_ties(results):
    # one more clip read exactly outweighs any precision
    n = len(results) + 1
    worse = results + [ClipScore("x", False, 0, 0, 1.0)]
    better = [ClipScore(r.label, r.ok, r.wrong, r.total, 0.0) for r in results] + [
        ClipScore("x", True, 0, 0, 0.0)]
    assert score(better, n) > score(worse, n)


def test_validation_split_is_refused(capsys):
    from vbc_core.cli import main

    code = main(["tune", "--modality", "mbc", "--split", "validation", "--trials", "1"])
    err = capsys.readouterr().err
    assert code != 0
    assert err.count("\n") == 1 and "never uses the validation split" in err


def test_two_worker_processes_finish_the_trials_together(toy_env, tmp_path):
    journal = str(tmp_path / "tune.journal")
    vbc(toy_env, "tune", "--modality", "toy", "--trials", "8", "--jobs", "2",
        "--storage", journal, "--study", "s", "--seed", "3", "--no-progress")
    assert_whole(trials_of(journal, "s"), 8)


def _worker_state(pid: int) -> tuple[int, bool] | None:
    """(parent pid, running) of process ``pid`` if it is a spawned multiprocessing worker,
    else None (from /proc; a zombie is not running). Not multiprocessing's resource tracker:
    it ends on its own once its parent has gone, a moment later on a loaded machine."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:  # it ended meanwhile
        return None
    if b"spawn_main" not in cmdline:
        return None
    return int(fields[1]), fields[0] != "Z"


def _workers_of(pid: int) -> list[int]:
    """The running spawned multiprocessing workers of process ``pid``."""
    out = []
    for proc in Path("/proc").glob("[0-9]*"):
        state = _worker_state(int(proc.name))
        if state is not None and state == (pid, True):
            out.append(int(proc.name))
    return out


def _alive(pid: int) -> bool:
    state = _worker_state(pid)
    return state is not None and state[1]


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_a_stopped_command_stops_its_workers(toy_env, tmp_path):
    """SIGTERM while both workers run a trial: the command ends, no worker outlives it (an
    orphan would go on adding trials), and the interrupted trials are marked failed.

    Everything waits on a condition with a generous deadline, never on a fixed sleep: a
    loaded machine only makes it slower."""
    journal = str(tmp_path / "tune.journal")
    env = {**toy_env, "TOY_CLIP_SECONDS": "0.5"}
    proc = start(env, "tune", "--modality", "toy", "--trials", "200", "--jobs", "2",
                 "--storage", journal, "--study", "s", "--no-progress")
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 300
        running = 0
        while running < 2:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the two workers never ran a trial at once"
            time.sleep(0.2)
            try:
                running = sum(t.state.name == "RUNNING" for t in trials_of(journal, "s"))
            except KeyError:  # the study is not created yet
                continue
        workers = _workers_of(proc.pid)
        assert len(workers) == 2
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=300)  # not communicate(): an orphan would hold its pipes open
        orphans = [pid for pid in workers if _alive(pid)]
    finally:
        for pid in workers:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
        proc.communicate()
    assert not orphans  # no worker outlived its command
    trials = trials_of(journal, "s")
    assert len(trials) < 200
    assert not [t.number for t in trials if not t.state.is_finished()]
    assert any(t.state.name == "FAIL" for t in trials)  # the interrupted ones


def test_two_commands_share_one_sqlite_study(toy_env, tmp_path):
    db = str(tmp_path / "tune.db")
    args = ("tune", "--modality", "toy", "--trials", "4", "--storage", db, "--study", "s",
            "--no-progress")
    procs = [start(toy_env, *args, "--seed", str(i)) for i in range(2)]
    for p in procs:
        _out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    assert_whole(trials_of(db, "s"), 8)
    # resumed: another command adds its trials to the same study
    vbc(toy_env, *args)
    assert_whole(trials_of(db, "s"), 12)


def test_best_configuration_is_a_config_file(toy_env, tmp_path):
    journal, best = str(tmp_path / "t.journal"), tmp_path / "best.toml"
    out = vbc(toy_env, "tune", "--modality", "toy", "--trials", "10", "--storage", journal,
              "--study", "s", "--seed", "1", "--out", str(best), "--no-progress", "--json")
    rep = json.loads(out.stdout)
    table = tomllib.loads(best.read_text())["decoder"]
    assert set(table) == {"x", "n", "mode"}
    assert table == rep["best"][0]["params"]
    assert rep["defaults"]["value"] == 100.0 and rep["best"][0]["value"] == 100.0
    # the CLI's --config takes the file: the toy benchmark reports the config it was given
    got = json.loads(vbc(toy_env, "bench", "--modality", "toy", "--config", str(best),
                         "--json").stdout)
    assert got["config"] == table and got["split"] == "dev"


def test_a_space_of_another_decoder_than_the_default_says_how_to_run_it(toy_env, tmp_path):
    # a space of another decoder than the modality's default one
    journal, best = str(tmp_path / "t.journal"), tmp_path / "best.toml"
    out = vbc(toy_env, "tune", "--modality", "toyold", "--trials", "3", "--storage", journal,
              "--study", "s", "--seed", "1", "--out", str(best), "--no-progress")
    assert f"vbc decode/bench --decoder old --config {best}" in out.stdout
    text = best.read_text()
    assert "# read with: vbc decode/bench --decoder old --config FILE" in text.splitlines()
    assert set(tomllib.loads(text)["decoder"]) == {"x"}
    # --report --out writes the same for the stored study
    again = tmp_path / "again.toml"
    vbc(toy_env, "tune", "--report", "--storage", journal, "--study", "s", "--out", str(again))
    assert again.read_text() == text


def test_hopeless_trials_are_pruned_at_the_first_clip(toy_env, tmp_path):
    journal = str(tmp_path / "t.journal")
    vbc(toy_env, "tune", "--modality", "toy", "--trials", "12", "--storage", journal,
        "--study", "s", "--seed", "5", "--no-progress")
    trials = trials_of(journal, "s")
    # After the defaults scored 100, a trial that misses clip 0 can no longer reach it.
    hopeless = [t for t in trials[1:] if abs(t.params["x"] - 0.3) >= 0.1]
    assert hopeless
    for t in hopeless:
        assert t.state.name == "PRUNED" and t.user_attrs["clips"] == 1
        assert t.intermediate_values == {1: pytest.approx(-500.0 if t.params["x"] > 0.8
                                                          else 0.0)}


def test_report_prints_plots_and_speaks_json(toy_env, tmp_path):
    journal, png = str(tmp_path / "t.journal"), tmp_path / "study.png"
    vbc(toy_env, "tune", "--modality", "toy", "--trials", "6", "--storage", journal,
        "--study", "s", "--seed", "2", "--no-progress")
    rep = json.loads(vbc(toy_env, "tune", "--report", "--storage", journal, "--study", "s",
                         "--json", "--plot", str(png)).stdout)
    assert rep["trials"] == 6 and rep["modality"] == "toy" and rep["split"] == "dev"
    assert rep["best"][0]["value"] == max(h["value"] for h in rep["history"]
                                          if h["state"] == "complete")
    assert set(rep["importances"]) <= {"x", "n", "mode"}
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    best = tmp_path / "best.toml"
    text = vbc(toy_env, "tune", "--report", "--storage", journal, "--study", "s",
               "--out", str(best)).stdout
    assert "study s: 6 trials" in text and "defaults: score 100.00" in text
    assert tomllib.loads(best.read_text())["decoder"] == rep["best"][0]["params"]
    missing = vbc(toy_env, "tune", "--report", "--storage", journal, "--study", "nope",
                  check=False)
    assert missing.returncode != 0 and missing.stderr.count("\n") == 1
    assert "no study 'nope'" in missing.stderr


def test_a_study_keeps_its_scoring(toy_env, tmp_path):
    journal = str(tmp_path / "t.journal")
    vbc(toy_env, "tune", "--modality", "toy", "--trials", "1", "--storage", journal,
        "--study", "s", "--no-progress")
    bad = vbc(toy_env, "tune", "--modality", "toy", "--trials", "1", "--storage", journal,
              "--study", "s", "--penalty", "1", check=False)
    assert bad.returncode != 0 and "made with penalty = 5.0" in bad.stderr


def test_a_study_of_another_space_is_refused_before_any_trial(toy_env, tmp_path):
    # a study of the removed legacy decoder: a flat gate_k, under scoring this run would keep
    from vbc_core.tune import open_storage

    journal, best = str(tmp_path / "t.journal"), tmp_path / "best.toml"
    study = optuna.create_study(storage=open_storage(journal), study_name="s1",
                                direction="maximize")
    for key, value in (("modality", "toy"), ("split", "dev"), ("clips", None),
                       ("penalty", 5.0)):
        study.set_user_attr(key, value)
    study.add_trial(optuna.trial.create_trial(
        params={"gate_k": 3.0}, value=50.0,
        distributions={"gate_k": optuna.distributions.FloatDistribution(0.0, 20.0)}))
    bad = vbc(toy_env, "tune", "--modality", "toy", "--trials", "1", "--storage", journal,
              "--study", "s1", "--out", str(best), "--no-progress", check=False)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr
    assert "study s1" in bad.stderr and "gate_k" in bad.stderr
    assert len(trials_of(journal, "s1")) == 1 and not best.exists()  # no trial run
    # --report --out: the same line, nothing written (its report alone still prints)
    bad = vbc(toy_env, "tune", "--report", "--storage", journal, "--study", "s1",
              "--out", str(best), check=False)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr
    assert "gate_k" in bad.stderr and not best.exists()
    assert "study s1: 1 trials" in vbc(toy_env, "tune", "--report", "--storage", journal,
                                       "--study", "s1").stdout


def test_mbc_declares_a_space_of_staged_fields_around_their_defaults():
    from vbc_bench.tuning import nested
    from vbc_mbc.stages.config import StagedConfig

    from vbc_core.plugins import get_plugin_manager
    from vbc_core.tune import defaults_in_space

    pm = get_plugin_manager()
    spec = pm.tunable("mbc")
    # the default (staged) decoder's space: no option picks another decoder
    assert spec.decoder == ""
    defaults = defaults_in_space(spec, spec.decoder_defaults)
    assert 6 <= len(defaults) <= 14 and all("." in k for k in defaults)
    assert StagedConfig.from_mapping(nested(dict(spec.decoder_defaults))) == StagedConfig()
    for p in spec.parameters:  # both ends of every range are configurations the decoder takes
        for end in (p.low, p.high):
            cfg = StagedConfig.from_mapping(nested({p.name: end}))
            *tables, name = p.name.split(".")
            table = cfg
            for t in tables:
                table = getattr(table, t)
            assert getattr(table, name) == end


def test_a_short_mbc_tune_writes_a_config_that_decode_reads(tmp_path, capsys):
    import cv2
    import numpy as np

    from vbc_core.cli import main

    # phase1's first dev clip is a short one (4 symbols at 5 m): the run takes seconds
    journal, best, cache = tmp_path / "t.journal", tmp_path / "best.toml", tmp_path / "clips"
    assert main(["tune", "--modality", "mbc", "--grammar", "phase1", "--trials", "2",
                 "--clips", "1", "--cache", str(cache), "--storage", str(journal),
                 "--study", "s", "--seed", "1", "--out", str(best), "--no-progress",
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert len(list(cache.glob("*.npy"))) == 1  # the one clip, rendered once
    assert rep["defaults"] is not None and rep["best"]
    text = best.read_text()
    table = tomllib.loads(text)["decoder"]
    assert set(table) <= {"search", "window", "lookback", "reader"}  # dotted keys: tables
    assert "read with" not in text  # the default decoder: no option needed
    # vbc decode --config reads it (a still view: no sender, exit 3, no config error)
    video = tmp_path / "still.mkv"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 30.0, (96, 64))
    frame = np.random.default_rng(0).integers(0, 255, (64, 96, 3)).astype(np.uint8)
    for _ in range(10):
        w.write(frame)
    w.release()
    rc = main(["decode", "--modality", "mbc", "--config", str(best), str(video), "--json",
               "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 3 and "no sender seen" in err and "config" not in err


def test_mbc_scores_its_clips_from_the_cache(tmp_path):
    from vbc_core.grammar_files import resolve_grammar
    from vbc_core.plugins import get_plugin_manager

    # phase1's first dev clip is a short one (4 symbols at 5 m): the test takes seconds
    default_grammar = resolve_grammar("phase1")
    spec = get_plugin_manager().tunable("mbc")
    spec.prepare(split="dev", clips=1, grammar=default_grammar, cache=tmp_path)
    cached = sorted(p.name for p in tmp_path.iterdir())
    assert len(cached) == 2  # one clip: its grey frames and its truth
    first = list(spec.evaluate(config={}, split="dev", clips=1, grammar=default_grammar,
                               cache=tmp_path))
    again = list(spec.evaluate(config={}, split="dev", clips=1, grammar=default_grammar,
                               cache=tmp_path))
    assert sorted(p.name for p in tmp_path.iterdir()) == cached
    assert first == again and len(first) == 1 and first[0].total == 1
    assert 0.0 <= first[0].precision <= 1.0
    # That clip (M04 [3, 1, 1, 1] at 5 m, dim, the sender at 0.7x) is read or refused, never
    # misread (with no check symbol in phase1 the parser refuses a reading far from a count).
    assert first[0].wrong == 0
    # a trial's dotted fields reach the staged decoder: one it refuses is named
    with pytest.raises(ValueError, match="gate_k"):
        list(spec.evaluate(config={"search.gate_k": -1.0}, split="dev", clips=1,
                           grammar=default_grammar, cache=tmp_path))


@pytest.mark.skipif(not os.environ.get("VBC_TEST_PG_URL"),
                    reason="set VBC_TEST_PG_URL=postgresql://... to run against PostgreSQL")
def test_two_commands_share_one_postgresql_study(toy_env):
    url, study = os.environ["VBC_TEST_PG_URL"], f"vbc-test-{uuid.uuid4().hex[:8]}"
    args = ("tune", "--modality", "toy", "--trials", "3", "--storage", url, "--study", study,
            "--no-progress")
    procs = [start(toy_env, *args, "--seed", str(i)) for i in range(2)]
    try:
        for p in procs:
            _out, err = p.communicate(timeout=300)
            assert p.returncode == 0, err
        assert_whole(trials_of(url, study), 6)
    finally:
        from vbc_core.tune import open_storage

        optuna.delete_study(study_name=study, storage=open_storage(url))
