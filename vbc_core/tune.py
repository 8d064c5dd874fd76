"""``vbc tune``: searching a modality's declared decoder parameters with Optuna.

A modality declares what may be tuned through the ``vbc_tunables`` hook (a
:class:`~vbc_core.interfaces.TuningSpec`: parameters with ranges, and an ``evaluate`` that
scores a configuration clip by clip). This module turns that into an Optuna study:

* score = 100 * (clips read exactly - ``penalty`` * messages read that were never sent) / clips,
  so one wrong message costs as much as ``penalty`` lost ones (a robot acting on a wrong
  message is worse than one that asks again), plus the clips' mean reading precision (0-1,
  less than one clip's worth: it only orders configurations that read as many messages);
* after every clip the running score is reported, and the trial is pruned when Optuna's
  median pruner says so, or when even a perfect rest could no longer reach the best trial
  (a sure loss: the bound is exact);
* the first trial of a new study is the defaults, so the study always shows what tuning gained;
* storage is a local journal file by default, SQLite for ``*.db`` / ``*.sqlite``, or any
  RDB URL Optuna takes (``postgresql://...``): several ``vbc tune`` processes, on one machine
  (``--jobs``) or many, share one study through it — Optuna hands each trial to one process.

The validation split is never used here (:func:`check_split` refuses it): parameters are chosen
on dev only, and validation stays an honest measure of what they do on unseen scenes.

Optuna is an optional dependency (``pip install 'vbc[tune]'``), imported only when tuning.
"""

from __future__ import annotations

import logging
import math
import multiprocessing as mp
import signal
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .interfaces import ClipScore, TunableParameter, TuningSpec

log = logging.getLogger(__name__)

#: One wrong message costs as much as this many messages not read.
DEFAULT_PENALTY = 5.0
DEFAULT_STORAGE = "vbc-tune.journal"
#: The median pruner judges a trial only after this many clips (and four finished trials).
WARMUP_CLIPS = 4
#: A user attribute marking the trial that ran the defaults.
DEFAULTS_ATTR = "defaults"


class TuneError(ValueError):
    """Bad tuning input: the validation split, an unknown study, a space that does not fit."""


def check_split(split: str) -> str:
    if split == "validation":
        raise TuneError("vbc tune never uses the validation split: parameters are chosen on "
                        "dev, and validation measures them on scenes they were not chosen on")
    if split != "dev":
        raise TuneError(f"unknown split {split!r} (vbc tune uses dev)")
    return split


def score(results: Iterable[ClipScore], total: int, penalty: float = DEFAULT_PENALTY) -> float:
    """The objective over ``total`` clips of which ``results`` are done (the rest count 0):
    100 x (clips read exactly - ``penalty`` x wrong messages) / clips, plus the mean
    ``precision`` (0 to 1: less than one clip's worth, so it only breaks ties)."""
    ok = wrong = 0
    prec = 0.0
    for r in results:
        ok += bool(r.ok)
        wrong += int(r.wrong)
        prec += min(max(float(r.precision), 0.0), 1.0)
    return (100.0 * (ok - penalty * wrong) + prec) / max(total, 1)


def best_possible(results: Sequence[ClipScore], total: int, penalty: float) -> float:
    """The highest final score a trial can still reach: every remaining clip read exactly
    and perfectly precisely."""
    rest = max(total - len(results), 0)
    return score(results, total, penalty) + 101.0 * rest / max(total, 1)


def import_optuna() -> Any:
    try:
        import optuna
    except ImportError:
        raise TuneError("vbc tune needs Optuna: pip install 'vbc[tune]'") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def open_storage(url: str | None) -> Any:
    """An Optuna storage: a journal file (default), SQLite for ``*.db``, or an RDB URL."""
    optuna = import_optuna()
    url = url or DEFAULT_STORAGE
    if url.endswith((".db", ".sqlite", ".sqlite3")) and "://" not in url:
        url = f"sqlite:///{Path(url).resolve()}"
    if "://" in url:
        return _rdb(optuna, url)
    from optuna.storages.journal import JournalFileBackend, JournalFileOpenLock

    path = str(Path(url).resolve())
    return optuna.storages.JournalStorage(JournalFileBackend(path, JournalFileOpenLock(path)))


def _rdb(optuna: Any, url: str, attempts: int = 5) -> Any:
    """An RDB storage. Processes that open a new database at once race to create its tables
    (one gets a unique-constraint error on SQLite): the loser tries again and finds them."""
    from sqlalchemy.exc import SQLAlchemyError

    for attempt in range(attempts):
        try:
            with warnings.catch_warnings():  # the heartbeat is "experimental" since Optuna 2
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                return optuna.storages.RDBStorage(url, heartbeat_interval=60,
                                                  grace_period=180)
        except SQLAlchemyError:
            if attempt == attempts - 1:
                raise
            time.sleep(0.2 * (attempt + 1))
    raise AssertionError("unreachable")


def suggest(trial: Any, parameters: Sequence[TunableParameter]) -> dict[str, Any]:
    """A configuration from ``trial`` over the declared space."""
    out: dict[str, Any] = {}
    for p in parameters:
        if p.choices:
            out[p.name] = trial.suggest_categorical(p.name, list(p.choices))
        elif p.is_int:
            out[p.name] = trial.suggest_int(p.name, int(p.low), int(p.high),
                                            step=int(p.step or 1), log=p.log)
        else:
            out[p.name] = trial.suggest_float(p.name, float(p.low), float(p.high),
                                              step=p.step, log=p.log)
    return out


def defaults_in_space(spec: TuningSpec, defaults: Mapping[str, Any]) -> dict[str, Any]:
    """The defaults of the tuned parameters; every one must be a decoder parameter and lie
    within its range (or the defaults trial could not be run)."""
    out = {}
    for p in spec.parameters:
        if p.name not in defaults:
            raise TuneError(f"{spec.name}: tunable {p.name} is not a decoder parameter")
        if not p.contains(defaults[p.name]):
            raise TuneError(f"{spec.name}: the default {p.name} = {defaults[p.name]!r} lies "
                            "outside its tuning range")
        out[p.name] = defaults[p.name]
    return out


@dataclass
class Job:
    """Everything a worker needs to run trials (picklable: it crosses to spawned processes)."""

    modality: str
    storage: str | None
    study: str
    trials: int
    split: str = "dev"
    clips: int | None = None
    grammar: str | None = None
    cache: str | None = None
    penalty: float = DEFAULT_PENALTY
    seed: int | None = None


def create_study(job: Job, defaults: Mapping[str, Any] | None) -> tuple[Any, bool]:
    """Create (or load) the study; a new one gets the defaults as its first trial."""
    optuna = import_optuna()
    storage = open_storage(job.storage)
    try:
        study = optuna.create_study(storage=storage, study_name=job.study, direction="maximize")
    except optuna.exceptions.DuplicatedStudyError:
        return optuna.load_study(study_name=job.study, storage=storage), False
    study.set_user_attr("modality", job.modality)
    study.set_user_attr("split", job.split)
    study.set_user_attr("clips", job.clips)
    study.set_user_attr("penalty", job.penalty)
    if defaults:
        study.enqueue_trial(dict(defaults), user_attrs={DEFAULTS_ATTR: True})
    return study, True


def parameters_outside(study: Any, names: Iterable[str]) -> list[str]:
    """The parameters ``study``'s trials were given that are not in ``names`` (sorted): a
    study of another decoder or space (the removed legacy decoder's flat ``gate_k``), whose
    scores do not compare with this space's and whose best trial no ``--config`` takes."""
    seen: set[str] = set()
    for t in study.get_trials(deepcopy=False):
        seen.update(t.params)
    return sorted(seen - set(names))


def _objective(optuna: Any, spec: TuningSpec, job: Job, grammar: Any, study: Any):
    def objective(trial: Any) -> float:
        config = suggest(trial, spec.parameters)
        done: list[ClipScore] = []
        results = spec.evaluate(config=config, split=job.split, clips=job.clips,
                                grammar=grammar, cache=job.cache)
        try:
            for r in results:
                done.append(r)
                step = len(done)
                trial.report(score(done, step, job.penalty), step)
                if trial.should_prune():
                    raise optuna.TrialPruned(f"median pruner after {step} clips")
                if step < r.total:
                    best = _best_value(study)
                    if best is not None and best_possible(done, r.total, job.penalty) < best:
                        raise optuna.TrialPruned(f"cannot reach the best after {step} clips")
        finally:
            close = getattr(results, "close", None)
            if close is not None:
                close()
            trial.set_user_attr("ok", sum(r.ok for r in done))
            trial.set_user_attr("wrong", sum(r.wrong for r in done))
            trial.set_user_attr("clips", len(done))
            trial.set_user_attr("precision", round(
                sum(r.precision for r in done) / len(done), 4) if done else None)
        return score(done, len(done), job.penalty)

    return objective


def _best_value(study: Any) -> float | None:
    try:
        return float(study.best_value)
    except ValueError:  # no completed trial yet
        return None


def run_trials(job: Job, spec: TuningSpec | None = None, on_trial: Any = None) -> None:
    """Run ``job.trials`` trials of the study in this process (a worker)."""
    optuna = import_optuna()
    from .grammar_files import resolve_grammar
    from .plugins import get_plugin_manager

    if spec is None:
        spec = get_plugin_manager().tunable(job.modality)
    grammar = resolve_grammar(job.grammar)
    study = optuna.load_study(
        study_name=job.study, storage=open_storage(job.storage),
        sampler=optuna.samplers.TPESampler(seed=job.seed, multivariate=True,
                                           constant_liar=True),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=4, n_warmup_steps=WARMUP_CLIPS))
    callbacks = [on_trial] if on_trial else None
    study.optimize(_objective(optuna, spec, job, grammar, study), n_trials=job.trials,
                   callbacks=callbacks, catch=(ValueError,))


def _interrupt(_signum: int, _frame: Any) -> None:
    raise KeyboardInterrupt


def _stop_on_sigterm() -> Any:
    """SIGTERM raises KeyboardInterrupt here (Optuna then marks the running trial failed);
    returns the previous handler (None off the main thread, where nothing changes)."""
    try:
        return signal.signal(signal.SIGTERM, _interrupt)
    except ValueError:
        return None


def _worker(job: Job) -> None:
    import cv2

    _stop_on_sigterm()
    cv2.setNumThreads(1)
    logging.basicConfig(level=logging.WARNING, format="vbc: %(levelname)s: %(name)s: %(message)s")
    run_trials(job)


def run(job: Job, jobs: int = 1, spec: TuningSpec | None = None, progress: bool = False
        ) -> Any:
    """Run ``job.trials`` trials over ``jobs`` processes; returns the study.

    With ``jobs`` > 1 the trials are shared out (``trials // jobs`` each, the remainder to the
    first), every process a separate Optuna worker on the same storage, exactly as separate
    ``vbc tune`` commands on other machines would be.
    """
    from .progress import bar

    optuna = import_optuna()
    study = optuna.load_study(study_name=job.study, storage=open_storage(job.storage))
    start = len(study.get_trials(deepcopy=False))
    with bar(job.trials, progress, desc=f"tune {job.modality}", unit="trial") as pbar:
        if jobs <= 1:
            def on_trial(_study: Any, trial: Any) -> None:
                pbar.set_postfix_str(_trial_note(trial), refresh=False)
                pbar.update(1)

            run_trials(job, spec, on_trial=on_trial)
            return study
        shares = [job.trials // jobs + (i < job.trials % jobs) for i in range(jobs)]
        ctx = mp.get_context("spawn")
        procs = []
        for i, n in enumerate(shares):
            if n:
                seed = None if job.seed is None else job.seed + i
                w = Job(**{**job.__dict__, "trials": n, "seed": seed})
                procs.append(ctx.Process(target=_worker, args=(w,), daemon=True))
        for p in procs:
            p.start()
        seen = 0
        previous = _stop_on_sigterm()
        try:
            while any(p.is_alive() for p in procs):
                time.sleep(1.0)
                done = _finished(study, start)
                if done > seen:
                    pbar.update(done - seen)
                    seen = done
        finally:
            # Interrupted (Ctrl-C, SIGTERM): the workers stop too, each marking its running
            # trial failed, instead of running on as orphans.
            for p in procs:
                if p.is_alive():
                    p.terminate()
            for p in procs:
                p.join()
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
        failed = [p.exitcode for p in procs if p.exitcode]
        if failed:
            raise TuneError(f"{len(failed)} tuning worker(s) failed (exit {failed[0]})")
    return study


def _finished(study: Any, start: int) -> int:
    from optuna.trial import TrialState

    states = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL)
    return sum(1 for t in study.get_trials(deepcopy=False, states=states)
               if t.number >= start)


def _trial_note(trial: Any) -> str:
    value = "pruned" if trial.value is None else f"{trial.value:.1f}"
    return f"#{trial.number} {value}"


def report(study: Any, top: int = 5) -> dict[str, Any]:
    """The study as a JSON-able mapping: counts, the best trials, the defaults trial,
    parameter importances (Optuna's default evaluator; none with fewer than two completed
    trials)."""
    optuna = import_optuna()
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    states: dict[str, int] = {}
    for t in trials:
        states[t.state.name.lower()] = states.get(t.state.name.lower(), 0) + 1
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    ranked = sorted(complete, key=lambda t: -t.value)

    def row(t: Any) -> dict[str, Any]:
        return {"number": t.number, "value": round(t.value, 3), "ok": t.user_attrs.get("ok"),
                "wrong": t.user_attrs.get("wrong"), "clips": t.user_attrs.get("clips"),
                "precision": t.user_attrs.get("precision"),
                "defaults": bool(t.user_attrs.get(DEFAULTS_ATTR)), "params": t.params}

    defaults = next((row(t) for t in complete if t.user_attrs.get(DEFAULTS_ATTR)), None)
    importances: dict[str, float] = {}
    if len(complete) >= 2:
        try:
            with warnings.catch_warnings():  # "importances will be equal": shown as such
                warnings.simplefilter("ignore", UserWarning)
                importances = {k: round(float(v), 4) for k, v in
                               optuna.importance.get_param_importances(study).items()}
        except (ValueError, RuntimeError) as exc:
            log.info("no parameter importances: %s", exc)
    return {"study": study.study_name, **study.user_attrs, "trials": len(trials),
            "states": states, "best": [row(t) for t in ranked[:top]], "defaults": defaults,
            "importances": importances,
            "history": [{"number": t.number, "value": t.value, "state": t.state.name.lower()}
                        for t in trials]}


def format_report(rep: Mapping[str, Any]) -> str:
    """The report for people."""
    lines = [f"study {rep['study']}: {rep['trials']} trials ("
             + ", ".join(f"{n} {s}" for s, n in sorted(rep["states"].items())) + ")"]
    for key in ("modality", "split", "clips", "penalty"):
        if key in rep:
            value = rep[key] if rep[key] is not None else "the modality's default"
            lines.append(f"  {key}: {value}")
    if rep.get("defaults"):
        d = rep["defaults"]
        lines.append(f"defaults: score {d['value']:.2f} (trial {d['number']}, {d['ok']}/"
                     f"{d['clips']} clips read exactly, {d['wrong']} wrong messages, "
                     f"precision {d['precision']})")
    lines.append("best trials:")
    for b in rep["best"]:
        params = ", ".join(f"{k}={_fmt(v)}" for k, v in b["params"].items())
        tag = " (defaults)" if b["defaults"] else ""
        lines.append(f"  #{b['number']}{tag}: score {b['value']:.2f}, {b['ok']}/{b['clips']} "
                     f"exact, {b['wrong']} wrong, precision {b['precision']}: {params}")
    if rep["importances"]:
        lines.append("parameter importances:")
        for k, v in rep["importances"].items():
            lines.append(f"  {k:<28} {v:.3f}")
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def best_toml(study: Any, defaults: Mapping[str, Any], use: str = "") -> str:
    """The best trial's configuration as a TOML file ``--config`` accepts (``[decoder]``);
    ``use``: the options that pick the tuned decoder (``TuningSpec.decoder``), said in its
    header."""
    best = study.best_trial
    head = [f"# vbc tune: study {study.study_name}, best trial #{best.number}, score "
            f"{best.value:.2f} ({best.user_attrs.get('ok')}/{best.user_attrs.get('clips')} "
            f"clips exact, {best.user_attrs.get('wrong')} wrong messages, precision "
            f"{best.user_attrs.get('precision')})"]
    base = next((t for t in study.get_trials(deepcopy=False)
                 if t.user_attrs.get(DEFAULTS_ATTR) and t.value is not None), None)
    if base is not None:
        head.append(f"# the defaults scored {base.value:.2f} on the same clips")
    head.append(f"# split {study.user_attrs.get('split')}, clips "
                f"{study.user_attrs.get('clips') or best.user_attrs.get('clips')}, penalty "
                f"{study.user_attrs.get('penalty')}")
    if use:
        head.append(f"# read with: vbc decode/bench {use} --config FILE")
    body = ["[decoder]"]
    for k, v in sorted(best.params.items()):
        if k not in defaults:
            raise TuneError(f"study parameter {k} is not a decoder parameter of this modality")
        body.append(f"{k} = {_toml_value(_like(v, defaults[k]))}")
    return "\n".join(head + body) + "\n"


def _like(value: Any, default: Any) -> Any:
    """``value`` in the default's type (a float parameter tuned to 3 is still 3.0)."""
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise TuneError(f"cannot write {v} to TOML")
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise TuneError(f"cannot write {type(v).__name__} {v!r} to TOML")


def plot_report(rep: Mapping[str, Any], out: str) -> None:
    """Two panels: every trial's score with the best so far, and the parameter importances."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    xs = [h["number"] for h in rep["history"] if h["value"] is not None
          and h["state"] == "complete"]
    ys = [h["value"] for h in rep["history"] if h["value"] is not None
          and h["state"] == "complete"]
    ax1.plot(xs, ys, "o", label="completed trial")
    pruned = [(h["number"], h["value"]) for h in rep["history"]
              if h["state"] == "pruned" and h["value"] is not None]
    if pruned and ys:
        # a pruned trial's last running score, where it lies within the completed ones' span
        lo = min(ys) - 0.5 * (max(ys) - min(ys) + 1e-9)
        shown = [(n, v) for n, v in pruned if v >= lo]
        if shown:
            ax1.plot(*zip(*shown, strict=True), "x", color="grey", label="pruned (last report)")
    best, run_best = [], -math.inf
    for y in ys:
        run_best = max(run_best, y)
        best.append(run_best)
    ax1.step(xs, best, where="post", label="best so far")
    if rep.get("defaults"):
        ax1.axhline(rep["defaults"]["value"], color="grey", ls="--", label="defaults")
    ax1.set_xlabel("trial")
    ax1.set_ylabel("score")
    ax1.set_title(f"study {rep['study']}")
    ax1.legend(loc="lower right")
    names = list(rep["importances"])[::-1]
    ax2.barh(names, [rep["importances"][n] for n in names])
    ax2.set_xlabel("importance (Optuna's default evaluator)")
    ax2.set_title("parameter importances")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
