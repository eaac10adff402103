"""Pictures of a run folder, as PNG: where the robot drove (the paper's Figure 7), the episodes
of each experience on a timeline, each model's predictions against the measured values, and
the learning curves of the models folder.

Each `plot_*` function draws one picture from data already read and returns what it drew
(how many paths, episodes, points), so what a picture shows can be checked against its data.
`write_report` reads a run folder (what `roll run` or `make demo` writes: `events.mcap`, the
experience class files, `models/`, perhaps `summary.json`) and draws each picture whose inputs
are there, saying why it skipped the others.
"""

from __future__ import annotations

import bisect
import json
import logging
import math
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from roll_exec.events import Event
from roll_exec.mcap_log import NotAnMcapLog, RecognisedEpisode, RecordedRun, read_run
from roll_ros2.bag import is_bag
from roll_ros2.reader import read_bag_run
from roll_exec.specs import SpecError, load_spec

from .acquisition import ExperienceStore, LogNames, observe_events
from .errors import DamagedModelFile, RollError
from .model_files import ModelHistory, ModelRecord, read_model_file
from .observe import load_specs, names_shown, raw_experiences_to_observe
from .problems import learning_problem, read_model, training_set

PATHS, TIMELINE, PREDICTIONS, LEARNING_CURVES = "paths", "episodes", "predictions", "learning_curves"
log = logging.getLogger(__name__)
_OUTCOME_COLOURS = {"succeeded": "tab:green", "failed": "tab:red", "aborted": "tab:orange", "running": "tab:gray"}


@dataclass(frozen=True)
class Drawn:
    """A picture written: its name, its file, and what it shows (counts by what is drawn)."""

    name: str
    path: Path
    shows: dict[str, Any]


@dataclass(frozen=True)
class Skipped:
    """A picture not drawn, and why; `damaged` where a model file is not what roll saved."""

    name: str
    reason: str
    damaged: bool = False


@dataclass
class Report:
    drawn: list[Drawn] = field(default_factory=list)
    skipped: list[Skipped] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """What report.json holds: each picture's file and what it shows, and what was not drawn and why."""
        return {"drawn": {d.name: {"file": d.path.name, "shows": d.shows} for d in self.drawn},
                "skipped": [{"picture": s.name, "reason": s.reason} for s in self.skipped]}


def _save(figure: Figure, path: Path) -> Path:
    FigureCanvasAgg(figure)  # the Agg canvas: PNG without a display
    figure.savefig(path, dpi=110)
    return path


# -- the paths the robot drove ------------------------------------------------------------------

@dataclass(frozen=True)
class DrivenPath:
    """The positions a pose fluent took during one run of a routine (task None: the whole run)."""

    task: int | None
    begin: float
    end: float
    outcome: str
    xy: list[tuple[float, float]]


def pose_trace(events: Iterable[Event], fluent: str) -> list[tuple[float, float, float]]:
    """(t, x, y) of every change of a pose(x, y, theta) fluent."""
    return [(event[1], float(event[3][1]), float(event[3][2])) for event in events
            if event[0] == "fluent" and event[2] == fluent and _is_pose(event[3])]


def _is_pose(value: Any) -> bool:
    return isinstance(value, tuple) and len(value) == 4 and value[0] == "pose"


def driven_paths(events: Sequence[Event], fluent: str = "robot_pose", routine: str = "go2pose") -> list[DrivenPath]:
    """One path for each run of `routine`, from the pose holding at its begin to its end; the
    whole trace as one path if the routine never ran."""
    trace = pose_trace(events, fluent)
    if not trace:
        return []
    spans: dict[int, list[Any]] = {}
    for event in events:
        if event[0] == "task_begin" and event[5] == routine:
            spans[event[2]] = [event[1], None, None]
        elif event[0] == "task_end" and event[2] in spans:
            spans[event[2]][1:] = [event[1], _outcome_name(event[3])]
    if not spans:
        return [DrivenPath(None, trace[0][0], trace[-1][0], "succeeded", [(x, y) for _, x, y in trace])]
    times = [t for t, _, _ in trace]
    paths = []
    for task, (begin, end, outcome) in spans.items():
        if end is None:  # still running where the log ends
            end, outcome = trace[-1][0], "running"
        first = max(bisect.bisect_right(times, begin) - 1, 0)  # the pose holding at the begin
        last = bisect.bisect_right(times, end)
        paths.append(DrivenPath(task, begin, end, outcome, [(x, y) for _, x, y in trace[first:last]]))
    return paths


def _outcome_name(outcome: Any) -> str:
    return "failed" if isinstance(outcome, tuple) else str(outcome)


def plot_paths(paths: Sequence[DrivenPath], path: Path, title: str, kitchen: bool = True) -> dict[str, Any]:
    """The paths in the plane, each from a circle to a cross, succeeded ones shaded from early
    (dark) to late (light), failed red, aborted orange, one still running where the log ends
    grey; the kitchen's furniture and places."""
    figure = Figure(figsize=(7.5, 6.5))
    axes = figure.add_subplot()
    if kitchen:
        _draw_kitchen(axes)
    shades = colormaps["viridis"]
    for number, driven in enumerate(paths):
        xs, ys = zip(*driven.xy, strict=True)
        colour = (shades(number / max(len(paths) - 1, 1) * 0.85) if driven.outcome == "succeeded"
                  else _OUTCOME_COLOURS.get(driven.outcome, "tab:red"))
        style = {"aborted": "--", "running": ":"}.get(driven.outcome, "-")
        axes.plot(xs, ys, style, color=colour, linewidth=1.4, alpha=0.9)
        axes.plot(xs[0], ys[0], "o", color=colour, markersize=4)
        axes.plot(xs[-1], ys[-1], "x", color=colour, markersize=6)
    outcomes = sorted({driven.outcome for driven in paths})
    axes.set_title(f"{title}: {len(paths)} paths ({', '.join(outcomes)})")
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_aspect("equal", adjustable="datalim")
    axes.grid(True, alpha=0.3)
    _save(figure, path)
    return {"paths": len(paths), "points": sum(len(d.xy) for d in paths),
            "outcomes": {o: sum(d.outcome == o for d in paths) for o in outcomes}}


def _draw_kitchen(axes: Any) -> None:
    """The tops of the simulated kitchen's furniture and the places the robot stands at."""
    from roll_sim.world import PLACES, SURFACES

    for surface in SURFACES.values():
        axes.add_patch(Rectangle((surface.x0, surface.y0), surface.x1 - surface.x0, surface.y1 - surface.y0,
                                 facecolor="0.88", edgecolor="0.45", zorder=0))
        axes.text((surface.x0 + surface.x1) / 2, (surface.y0 + surface.y1) / 2, surface.name,
                  ha="center", va="center", fontsize=8, color="0.3", zorder=1)
    for name, place in PLACES.items():
        axes.plot(place.x, place.y, marker=(3, 0, math.degrees(place.theta) - 90), color="0.4",
                  markersize=7, linestyle="none", zorder=1)
        axes.annotate(name, (place.x, place.y), xytext=(4, -10), textcoords="offset points", fontsize=7, color="0.4")


# -- episodes on a timeline ---------------------------------------------------------------------

def _sub_rows(episode: RecognisedEpisode) -> Iterable[tuple[str, float, float, str]]:
    """(path of the sub-automaton, begin, end, outcome) of every sub-episode, at any depth."""
    stack = [(sub, sub.automaton) for sub in episode.sub_episodes]
    while stack:
        sub, name = stack.pop(0)
        yield name, sub.begin, sub.end, sub.outcome
        stack += [(below, f"{name}/{below.automaton}") for below in sub.sub_episodes]


def plot_timeline(episodes: Sequence[RecognisedEpisode], path: Path, title: str) -> dict[str, Any]:
    """A row for each experience's episodes, below it a row for each of its sub-automata; kept
    episodes filled by outcome, discarded ones hatched grey."""
    rows: list[tuple[str, list[tuple[float, float, str, bool]]]] = []
    index: dict[str, int] = {}
    counts: dict[str, dict[str, int]] = {}

    def bar(row: str, begin: float, end: float, outcome: str, kept: bool) -> None:
        if row not in index:
            index[row] = len(rows)
            rows.append((row, []))
        rows[index[row]][1].append((begin, end, outcome, kept))

    for episode in episodes:
        count = counts.setdefault(episode.experience, {"episodes": 0, "kept": 0, "sub_episodes": 0})
        count["episodes"] += 1
        count["kept"] += episode.reaction == "keep"
        bar(episode.experience, episode.begin, episode.end, episode.outcome, episode.reaction == "keep")
        for name, begin, end, outcome in _sub_rows(episode):
            count["sub_episodes"] += 1
            bar(f"{episode.experience}: {name}", begin, end, outcome, True)
    figure = Figure(figsize=(11, max(2.4, 1.2 + 0.55 * len(rows))))
    axes = figure.add_subplot()
    for number, (_, bars) in enumerate(rows):
        for begin, end, outcome, kept in bars:
            width = max(end - begin, 1e-3)
            if kept:
                axes.broken_barh([(begin, width)], (number - 0.35, 0.7), facecolors=_OUTCOME_COLOURS[outcome],
                                 edgecolors="black", linewidth=0.4)
            else:
                axes.broken_barh([(begin, width)], (number - 0.35, 0.7), facecolors="0.8", edgecolors="0.3",
                                 hatch="//", linewidth=0.4)
    axes.set_yticks(range(len(rows)), [name for name, _ in rows], fontsize=8)
    axes.invert_yaxis()
    axes.set_xlabel("simulation time (s)")
    total = sum(c["episodes"] for c in counts.values())
    axes.set_title(f"{title}: {total} episodes; green succeeded, red failed, orange aborted, hatched discarded")
    axes.grid(True, axis="x", alpha=0.3)
    figure.tight_layout()
    _save(figure, path)
    return {"experiences": counts, "rows": len(rows)}


# -- predicted against measured -------------------------------------------------------------------

@dataclass(frozen=True)
class ModelPredictions:
    """A model's predictions of one output for the stored experiences it can be computed for;
    `group` says of each whether the model was fit on it, validated on it, or never saw it."""

    problem: str
    output: str
    system: str
    measured: np.ndarray
    predicted: np.ndarray
    group: list[str]  # "fit on", "held out" or "not seen"


def model_predictions(folder: Path, store: ExperienceStore) -> tuple[list[ModelPredictions], list[Skipped]]:
    """For each model in use in `folder/models/`, its predictions for the stored experiences of
    its problem, with the problem's specs loaded from the files its record names."""
    predictions, skipped = [], []
    for model_file in sorted((folder / "models").glob("*.skops")):
        try:
            predictions += _predictions_of(model_file, store)
        except DamagedModelFile as error:
            skipped.append(Skipped(PREDICTIONS, f"{model_file.name}: {error}", damaged=True))
        except (RollError, SpecError, OSError) as error:
            skipped.append(Skipped(PREDICTIONS, f"{model_file.name}: {error}"))
    return predictions, skipped


def _predictions_of(model_file: Path, store: ExperienceStore) -> list[ModelPredictions]:
    _, record = read_model_file(model_file)
    _load_specs_of(record)
    problem = learning_problem(record.problem)
    estimator, record = read_model(model_file, problem)
    data = training_set(problem, store[problem.parent].retrieve())
    if data.y.dtype.kind != "f":
        raise RollError(f"{problem.id} predicts symbols; predicted against measured is drawn for numbers")
    if not len(data):
        raise RollError(f"no stored experience of {problem.parent} gives a row of {problem.id}")
    fit_on, held_out = set(record.experiences), set(record.held_out)
    group = ["fit on" if key in fit_on else "held out" if key in held_out else "not seen" for key in data.keys()]
    predicted = np.asarray(estimator.predict(data.X), dtype=float).reshape(len(data), -1)
    measured = data.y.reshape(len(data), -1)
    return [ModelPredictions(problem.id, output, record.system, measured[:, i], predicted[:, i], group)
            for i, output in enumerate(problem.outputs)]


def _load_specs_of(record: ModelRecord) -> None:
    """The spec files a model was learned with, the experiences' before the problem's."""
    files = dict.fromkeys([*(file for _, file, _ in record.experience_specs), record.spec_file])
    for file in files:
        load_spec(file)


_GROUP_STYLE = {"fit on": ("o", "tab:blue"), "held out": ("s", "tab:orange"), "not seen": ("^", "tab:green")}


def plot_predictions(models: Sequence[ModelPredictions], path: Path) -> dict[str, Any]:
    """One panel per model and output: predicted against measured, the diagonal where they agree."""
    columns = min(len(models), 3)
    rows = math.ceil(len(models) / columns)
    figure = Figure(figsize=(5 * columns, 4.6 * rows))
    shown: dict[str, dict[str, int]] = {}
    for number, model in enumerate(models):
        axes = figure.add_subplot(rows, columns, number + 1)
        for group, (marker, colour) in _GROUP_STYLE.items():
            chosen = [i for i, g in enumerate(model.group) if g == group]
            if chosen:
                axes.scatter(model.measured[chosen], model.predicted[chosen], marker=marker, color=colour, s=18,
                             alpha=0.8, label=f"{group} ({len(chosen)}, mean abs. error {_mean_error(model, chosen):.3g})")
        low = float(min(model.measured.min(), model.predicted.min()))
        high = float(max(model.measured.max(), model.predicted.max()))
        axes.plot([low, high], [low, high], color="0.5", linewidth=1)
        axes.set_xlabel(f"measured {model.output}")
        axes.set_ylabel(f"predicted {model.output}")
        axes.set_title(f"{model.problem} ({model.system})", fontsize=10)
        axes.legend(fontsize=7, loc="upper left")
        axes.grid(True, alpha=0.3)
        shown[f"{model.problem}.{model.output}"] = {
            group: {"points": len(chosen), "mean_absolute_error": _mean_error(model, chosen)}
            for group in _GROUP_STYLE if (chosen := [i for i, g in enumerate(model.group) if g == group])}
    figure.tight_layout()
    _save(figure, path)
    return {"models": shown}


def _mean_error(model: ModelPredictions, rows: list[int]) -> float:
    return float(np.mean(np.abs(model.predicted[rows] - model.measured[rows])))


# -- learning curves ---------------------------------------------------------------------------------

def plot_learning_curves(history: ModelHistory, path: Path) -> dict[str, Any] | None:
    """Each problem's validation error at each learning attempt, against the experiences it had
    (fit on and held out); filled where the new model was put in use. None without attempts."""
    curves: dict[str, list[tuple[int, float, bool]]] = {}
    for entry in history.entries():
        if entry.validation_error is not None and math.isfinite(entry.validation_error):
            curves.setdefault(entry.problem, []).append(
                (entry.training + entry.held_out, entry.validation_error, entry.outcome == "registered"))
    if not curves:
        return None
    figure = Figure(figsize=(8, 5))
    axes = figure.add_subplot()
    for problem, points in curves.items():
        sizes, errors, registered = zip(*points, strict=True)
        line = axes.plot(sizes, errors, "-", linewidth=1.2, label=problem)[0]
        axes.scatter([s for s, r in zip(sizes, registered, strict=True) if r],
                     [e for e, r in zip(errors, registered, strict=True) if r], color=line.get_color(), s=30)
        axes.scatter([s for s, r in zip(sizes, registered, strict=True) if not r],
                     [e for e, r in zip(errors, registered, strict=True) if not r], facecolors="none",
                     edgecolors=line.get_color(), s=30)
    axes.set_xlabel("experiences (fit on and held out)")
    axes.set_ylabel("validation error")
    axes.set_title("learning curves: filled, the new model was put in use; hollow, the one in use stayed")
    axes.legend(fontsize=8)
    axes.grid(True, alpha=0.3)
    _save(figure, path)
    return {"problems": {problem: len(points) for problem, points in curves.items()}}


# -- a run folder ------------------------------------------------------------------------------------

def run_log(folder: Path) -> Path | None:
    """The run's MCAP log: events.mcap, else the folder's one .mcap file; a ROS 2 bag's folder is its own log."""
    if is_bag(folder) and not (folder / "events.mcap").is_file():
        return folder
    if (folder / "events.mcap").is_file():
        return folder / "events.mcap"
    logs = sorted(folder.glob("*.mcap"))
    return logs[0] if len(logs) == 1 else None


class _Collected:
    def __init__(self) -> None:
        self.episodes: list[RecognisedEpisode] = []

    def write_episodes(self, episodes: list[RecognisedEpisode]) -> None:
        self.episodes += episodes


def observed_episodes(recorded: RecordedRun, log_file: Path, specs: Sequence[Path],
                      experiences: Sequence[str]) -> list[RecognisedEpisode]:
    """The episodes of these raw experiences (none: all the specs define) a pass over the log's
    events with these specs recognises; the events are those read for the paths picture, not
    read again. What it would store goes to a folder of its own, removed afterwards, so the
    run folder is left as it was."""
    experiences = raw_experiences_to_observe(load_specs(specs), experiences)
    collected = _Collected()
    with tempfile.TemporaryDirectory(prefix="roll-report-") as scratch:
        store = ExperienceStore(scratch)
        try:
            observe_events(recorded.run, [recorded.events], experiences, store, source=str(log_file),
                           episode_sinks=[collected])
        finally:
            store.close()
    return collected.episodes


def what_to_observe(folder: Path, specs: Sequence[Path], experiences: Sequence[str]) -> tuple[list[Path], list[str]]:
    """The specs and raw experiences to observe a log without an episodes channel with: those
    given, else those summary.json names, else the raw experience the first model was learned
    from, with its specs. No experiences: all the specs' raw experiences."""
    if specs:
        return list(specs), list(experiences)
    summary = _summary(folder)
    if summary.get("specs"):
        return [Path(s) for s in summary["specs"]], list(experiences) or list(summary.get("experiences", {}))
    for model_file in sorted((folder / "models").glob("*.skops")):
        try:
            _, record = read_model_file(model_file)
        except RollError:
            continue
        if record.experience_specs:
            raw = record.experience_specs[0][0]
            return list(dict.fromkeys(Path(file) for _, file, _ in record.experience_specs)), list(experiences) or [raw]
    return [], list(experiences)


def _summary(folder: Path) -> dict[str, Any]:
    try:
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return summary if isinstance(summary, dict) else {}


def write_report(folder: str | Path, out: str | Path | None = None, *, specs: Sequence[Path] = (),
                 experiences: Sequence[str] = (), pose_fluent: str = "robot_pose", path_routine: str = "go2pose",
                 kitchen: bool = True) -> Report:
    """Draws the pictures of a run folder into `out` (default `folder/report`)."""
    folder = Path(folder)
    out = Path(out) if out is not None else folder / "report"
    out.mkdir(parents=True, exist_ok=True)
    report = Report()
    _log_pictures(folder, out, report, specs, experiences, pose_fluent, path_routine, kitchen)
    _model_pictures(folder, out, report)
    (out / "report.json").write_text(json.dumps(report.to_json(), indent=2) + "\n", encoding="utf-8")
    return report


def _log_pictures(folder: Path, out: Path, report: Report, specs: Sequence[Path], experiences: Sequence[str],
                  pose_fluent: str, path_routine: str, kitchen: bool) -> None:
    log_file = run_log(folder)
    if log_file is None:
        reason = f"{folder} has no events.mcap (nor a single other .mcap file)"
        report.skipped += [Skipped(PATHS, reason), Skipped(TIMELINE, reason)]
        return
    try:
        recorded = read_bag_run(log_file, specs) if is_bag(log_file) else read_run(log_file)
    except NotAnMcapLog as error:
        report.skipped += [Skipped(PATHS, str(error)), Skipped(TIMELINE, str(error))]
        return
    _paths_picture(recorded, log_file, out, report, pose_fluent, path_routine, kitchen)
    episodes = recorded.episodes
    if episodes is None:
        specs, experiences = what_to_observe(folder, specs, experiences)
        if not specs:
            report.skipped.append(Skipped(TIMELINE, f"{log_file} has no /roll/episodes channel and no spec "
                                                    "to observe it with: give --spec (and --experience)"))
            return
        try:
            episodes = observed_episodes(recorded, log_file, specs, experiences)
        except (RollError, SpecError) as error:
            report.skipped.append(Skipped(TIMELINE, f"observing {log_file} with {', '.join(map(str, specs))}: {error}"))
            return
    if not episodes:
        report.skipped.append(Skipped(TIMELINE, f"{log_file} holds no recognised episode"))
        return
    shows = plot_timeline(episodes, out / f"{TIMELINE}.png", recorded.run)
    report.drawn.append(Drawn(TIMELINE, out / f"{TIMELINE}.png", shows))


def _paths_picture(recorded: RecordedRun, log_file: Path, out: Path, report: Report, pose_fluent: str,
                   path_routine: str, kitchen: bool) -> None:
    paths = driven_paths(recorded.events, pose_fluent, path_routine)
    if not paths:
        report.skipped.append(Skipped(PATHS, f"the log has no pose(x, y, theta) values of the fluent {pose_fluent}"))
        return
    if paths[0].task is None:  # a misspelt routine would otherwise pass for a log without it
        log.warning("%s", _routine_not_run(recorded.events, path_routine, log_file, pose_fluent))
    title = f"{recorded.run}, {pose_fluent} during {path_routine}" if paths[0].task is not None else recorded.run
    shows = plot_paths(paths, out / f"{PATHS}.png", title, kitchen)
    report.drawn.append(Drawn(PATHS, out / f"{PATHS}.png", shows))


def _routine_not_run(events: Sequence[Event], routine: str, log_file: Path, fluent: str) -> str:
    """What the paths picture says of a routine the log never runs: the routines it runs, the
    nearest one, as roll observe's warnings of names a log never shows do."""
    names = LogNames()
    names.add(events)
    routines = names.tasks.get("routine", set())
    return (f"{PATHS}: the whole trace of {fluent} is drawn as one path: no routine {routine} runs in {log_file}"
            f"{names_shown(routine, routines, 'routine')}")


def check_experiences(specs: Sequence[Path], experiences: Sequence[str]) -> None:
    """Refuses (RollError) an experience to observe that is not a raw experience of the specs,
    naming those there are, as roll observe does; loads the specs when some are named."""
    if experiences:
        raw_experiences_to_observe(load_specs(specs), experiences)


def _model_pictures(folder: Path, out: Path, report: Report) -> None:
    if not any((folder / "models").glob("*.skops")):
        report.skipped.append(Skipped(PREDICTIONS, f"{folder / 'models'} holds no model file"))
    else:
        store = ExperienceStore(folder)
        try:
            predictions, skipped = model_predictions(folder, store)
        finally:
            store.close()
        report.skipped += skipped
        if predictions:
            shows = plot_predictions(predictions, out / f"{PREDICTIONS}.png")
            report.drawn.append(Drawn(PREDICTIONS, out / f"{PREDICTIONS}.png", shows))
    history = ModelHistory(folder / "models")
    shows = plot_learning_curves(history, out / f"{LEARNING_CURVES}.png")
    if shows is None:
        report.skipped.append(Skipped(LEARNING_CURVES, f"{history.path} records no learning attempt with a "
                                                       "validation error"))
    else:
        report.drawn.append(Drawn(LEARNING_CURVES, out / f"{LEARNING_CURVES}.png", shows))
