"""Pictures of what was learned: conditions over the demonstrations, the selection criteria.

Matplotlib (Agg backend, files only) is imported here and in :mod:`bt_learner_ros.bt.pictures` (the
tree), nowhere else in the core; import these modules only to draw. Every plotting function writes a
PNG and returns the data it drew, so that tests (and callers) check values, not pixels.

- :func:`plot_conditions` -- one PNG per action: each selected pre- and post-condition's feature over
  the aligned demonstrations (the per-action stretched axis of
  :func:`bt_learner_ros.preprocessing.align_actions`), millimetres, the learned range as a band, the
  pre- and post-condition phases shaded.
- :func:`plot_criteria` -- one PNG per action: every candidate feature's criterion value (VAD, SSD or
  VCA, mm^2) in the pre- and the post-condition phase against the threshold that was used; the
  features that are conditions (in ``conditions.json``, so corrections show) are marked. The values are
  the fitted selector's ``scores_`` (:func:`criterion_values`): the selector is fitted exactly as
  :func:`~bt_learner_ros.learning.pipeline.learn` fits it (:func:`~bt_learner_ros.learning.pipeline.select_conditions`),
  so the picture shows what learning selected, automatic threshold and jittering included.
- :func:`plot_replay` -- one PNG per demonstration: the person's action and the action the tree would
  run at each sample when replayed on it (:mod:`bt_learner_ros.learning.replay`), the samples where they
  differ and where the root returns SUCCESS marked.
- :func:`write_plots` -- all of them, and the tree (:func:`bt_learner_ros.bt.pictures.plot_tree`), for a
  folder written by ``bt-learn learn`` (``bt-learn plot``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.ticker import NullLocator  # noqa: E402

from bt_learner_ros.bt.pictures import DrawnNode, plot_tree  # noqa: E402
from bt_learner_ros.bt.tree import from_xml  # noqa: E402
from bt_learner_ros.data.dataset import Demonstration  # noqa: E402
from bt_learner_ros.learning.config import DEFAULT_THRESHOLDS  # noqa: E402
from bt_learner_ros.errors import CorrectionError  # noqa: E402
from bt_learner_ros.learning.learned_files import (  # noqa: E402
    CONDITIONS_FILE,
    REPORT_FILE,
    config_from_report,
    parse_conditions,
    report_demonstrations,
)
from bt_learner_ros.learning.pipeline import Selection, select_conditions  # noqa: E402
from bt_learner_ros.learning.preprocessing import (  # noqa: E402
    AlignedDemonstrations,
    align_actions,
    postcondition_phase,
    precondition_phase,
)
from bt_learner_ros.learning.ranges import ActionConditions  # noqa: E402
from bt_learner_ros.learning.replay import DemonstrationReplay, replay_recorded  # noqa: E402

MM = 1000.0
"""Millimetres per metre (features are stored in metres, plotted in millimetres)."""
_PHASE_COLOUR = {"pre": "#2c7bb6", "post": "#1a9641"}


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)


def _save_laid_out(fig: plt.Figure, path: Path | str) -> None:
    """Lay ``fig`` out (tight_layout), write it as a PNG and close it. tight_layout leaves a placeholder
    layout engine behind, and with any engine set savefig draws the whole figure once more before
    drawing it into the file; the layout is done, so the engine is dropped first (a 67-candidate criteria
    picture: 2.6 -> 2.2 s, the same pixels)."""
    fig.tight_layout()
    fig.set_layout_engine(None)
    fig.savefig(path, dpi=72)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------
# Conditions over the demonstrations.
# ---------------------------------------------------------------------------------------------

@dataclass
class ConditionSeries:
    """What one panel of :func:`plot_conditions` shows.

    Attributes:
        action, phase, feature: the condition (``phase`` is ``pre`` or ``post``).
        series_mm: the feature in every instance of the action, shape (n_instances, L), mm, on the
            per-action stretched axis.
        instances: the demonstration label of each row.
        range_mm: the learned range (min, max), mm.
        phase_samples: the condition's phase, ``(start, stop)`` stretched samples.
    """

    action: str
    phase: str
    feature: str
    series_mm: np.ndarray
    instances: list[str]
    range_mm: tuple[float, float]
    phase_samples: tuple[int, int]


def condition_series(aligned: AlignedDemonstrations, conditions: ActionConditions,
                     n_p: int) -> list[ConditionSeries]:
    """The data of :func:`plot_conditions` for one action: pre-conditions first, then post-conditions."""
    block = aligned.aligned[conditions.action]
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    labels = [aligned.demos[d].demo.label for d, _ in block.instances]
    phases = {"pre": precondition_phase(block.length, n_p), "post": postcondition_phase(block.length, n_p)}
    result = []
    for phase, ranges in (("pre", conditions.pre), ("post", conditions.post)):
        window = phases[phase]
        for feature, (low, high) in ranges.items():
            result.append(ConditionSeries(conditions.action, phase, feature, block.values[:, :, index[feature]] * MM,
                                          labels, (low * MM, high * MM), (window.start, window.stop)))
    return result


def plot_conditions(aligned: AlignedDemonstrations, conditions: ActionConditions, n_p: int, path: Path | str,
                    title: str = "") -> list[ConditionSeries]:
    """A PNG of every condition of one action over the aligned demonstrations (see the module doc).

    Args:
        aligned: the demonstrations on the per-action stretched axis.
        conditions: the action's conditions (ranges in metres).
        n_p: phase length N_p, stretched samples (the shaded phases).
        path: the PNG to write.
        title: the figure's title (default: the action and how many conditions).

    Returns:
        The data of each panel, in the order drawn.
    """
    panels = condition_series(aligned, conditions, n_p)
    block = aligned.aligned[conditions.action]
    columns = 4 if len(panels) > 4 else max(1, len(panels))
    rows = max(1, math.ceil(len(panels) / columns))
    height = 1.9 * rows + 1.6
    fig, axes = plt.subplots(rows, columns, figsize=(3.6 * columns, height), squeeze=False)
    x = np.arange(block.length)
    pre, post = precondition_phase(block.length, n_p), postcondition_phase(block.length, n_p)
    colours = plt.get_cmap("tab10")
    handles: list = []
    for k_ax, (ax, panel) in enumerate(zip(axes.flat, panels)):
        if k_ax < (rows - 1) * columns:
            ax.tick_params(labelbottom=False)
        ax.axvspan(pre.start - 0.5, pre.stop - 0.5, color=_PHASE_COLOUR["pre"], alpha=0.10, lw=0)
        ax.axvspan(post.start - 0.5, post.stop - 0.5, color=_PHASE_COLOUR["post"], alpha=0.10, lw=0)
        ax.axhspan(*panel.range_mm, color=_PHASE_COLOUR[panel.phase], alpha=0.30, lw=0)
        for k, (row, label) in enumerate(zip(panel.series_mm, panel.instances)):
            ax.plot(x, row, color=colours(k % 10), lw=1.0, label=label)
        ax.set_title(f"{panel.phase} {panel.feature}  [{panel.range_mm[0]:.1f}, {panel.range_mm[1]:.1f}] mm",
                     fontsize=8, color=_PHASE_COLOUR[panel.phase])
        ax.locator_params(axis="y", nbins=4)
        ax.tick_params(labelsize=7)
        if not handles:
            handles = ax.get_lines()
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    if not panels:
        axes.flat[0].text(0.5, 0.5, "no conditions", ha="center", va="center", transform=axes.flat[0].transAxes)
    legend = [Patch(color=_PHASE_COLOUR["pre"], alpha=0.3, label="learned range of a pre-condition"),
              Patch(color=_PHASE_COLOUR["post"], alpha=0.3, label="learned range of a post-condition"),
              Patch(color=_PHASE_COLOUR["pre"], alpha=0.1,
                    label=f"pre-condition phase ({pre.stop - pre.start} samples)"),
              Patch(color=_PHASE_COLOUR["post"], alpha=0.1,
                    label=f"post-condition phase ({post.stop - post.start} samples)"), *handles]
    fig.legend(handles=legend, loc="upper center", ncol=min(4, len(legend)), fontsize=8,
               bbox_to_anchor=(0.5, 1.0 - 0.45 / height))
    fig.suptitle(title or f"{conditions.action}: {len(conditions.pre)} pre- and {len(conditions.post)} "
                 f"post-conditions over {len(block.instances)} demonstrations", fontsize=12, y=1.0 - 0.1 / height,
                 va="top")
    fig.supxlabel(f"sample of the action, stretched to its longest demonstration ({block.length} samples); "
                  "feature values in mm", fontsize=9)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.55 / height, top=1.0 - 1.25 / height, hspace=0.45,
                        wspace=0.25)
    fig.savefig(path, dpi=72)
    plt.close(fig)
    return panels


# ---------------------------------------------------------------------------------------------
# Selection criteria.
# ---------------------------------------------------------------------------------------------

@dataclass
class CriterionValues:
    """Every candidate's criterion in one phase of one action, as the selector compares it.

    Attributes:
        action, phase: which (``pre`` or ``post``).
        selector: ``vad`` | ``ssd`` | ``vca``.
        threshold: the threshold M that was used, m^2.
        features: the candidates (F-hat), in column order.
        values: shape (n_features,), m^2, the fitted selector's ``scores_``: VAD -- the largest VAD over
            the phase (selected iff below M, eq. 3/4); SSD -- the smallest SSD(K), K = 1..K_max (selected
            iff below M, eq. 5); VCA -- the smallest VWD - VAD over the phase (selected iff above M,
            eq. 8; the selector's score with the sign turned).
        passes: whether the selector selected each feature (its fitted ``pre_`` / ``post_``, before the
            conditions were scoped to the task's objects).
        conditions: whether each feature is a condition in the conditions file (after corrections).
    """

    action: str
    phase: str
    selector: str
    threshold: float
    features: list[str]
    values: np.ndarray
    passes: np.ndarray
    conditions: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))


def criterion_values(selection: Selection, action: str, phase: str) -> CriterionValues:
    """The fitted selector's criterion for every candidate in one phase of one action (see
    :class:`CriterionValues`): its ``scores_`` and ``threshold_`` as :func:`~.pipeline.learn` fitted them
    (:func:`~.pipeline.select_conditions`), not computed again. VCA's score ``max(VAD - VWD)`` is shown
    as ``min(VWD - VAD)`` against M (eq. 8).

    Args:
        selection: steps 1-4 of learning, as :func:`~.pipeline.select_conditions` returns them.
        action: the action.
        phase: ``pre`` or ``post``.

    Raises:
        CorrectionError: the selector has no criterion (the baseline), or no such action or phase.
    """
    selector = selection.selector
    if selector.name not in DEFAULT_THRESHOLDS:
        raise CorrectionError(f"selector {selector.name!r} has no criterion to plot (expected vad, ssd or vca)")
    scores = selector.scores_.get((action, phase))  # type: ignore[union-attr]
    if scores is None:
        raise CorrectionError(f"no criterion of {action!r} in phase {phase!r}; the actions are "
                              f"{', '.join(selection.recorded.actions)}, the phases pre and post")
    features = list(scores)
    values = np.array([scores[f] for f in features], dtype=float)
    if selector.name == "vca":
        values = -values
    chosen = set((selector.pre_ if phase == "pre" else selector.post_)[action])
    passes = np.array([f in chosen for f in features], dtype=bool)
    return CriterionValues(action, phase, selector.name, float(selector.threshold_),  # type: ignore[union-attr]
                           features, values, passes)


def _decades(values: np.ndarray, threshold: float) -> float:
    """How many decades the positive ``values`` and ``threshold`` span (0 for fewer than two)."""
    shown = np.log10([v for v in (*values.tolist(), threshold) if v > 0])
    return float(shown.max() - shown.min()) if shown.size > 1 else 0.0


def plot_criteria(pre: CriterionValues, post: CriterionValues, path: Path | str) -> tuple[CriterionValues, ...]:
    """A PNG of the criterion of every candidate in the pre- and post-condition phase of one action,
    in mm^2, with the threshold as a line and the features that are conditions marked."""
    n = len(pre.features)
    fig, axes = plt.subplots(2, 1, figsize=(max(8.0, 0.16 * n + 2.0), 9.0), sharex=True)
    x = np.arange(n)
    for ax, data in zip(axes, (pre, post)):
        values = data.values * MM * MM
        threshold = data.threshold * MM * MM
        chosen = data.conditions if data.conditions.size == n else data.passes
        if data.selector == "vca":
            ax.set_yscale("symlog", linthresh=max(abs(threshold) / 10.0, 1e-6))
        else:
            ax.set_yscale("log")
            values = np.maximum(values, 1e-6)
            if _decades(values, threshold) > 1.0:
                # over more than a decade matplotlib labels no minor tick (LogFormatter's minor_thresholds):
                # they would be unlabelled marks, and making them was half the time of the picture
                ax.yaxis.set_minor_locator(NullLocator())
        ax.scatter(x[~chosen], values[~chosen], s=14, color="#969696", label="not a condition", zorder=2)
        ax.scatter(x[chosen], values[chosen], s=30, color=_PHASE_COLOUR[data.phase], marker="D",
                   label=f"{data.phase}-condition (in conditions.json)", zorder=3)
        overruled = chosen != data.passes
        if overruled.any():
            ax.scatter(x[overruled], values[overruled], s=90, facecolors="none", edgecolors="#d7191c",
                       label="edited: criterion says otherwise", zorder=4)
        side = "above" if data.selector == "vca" else "below"
        ax.axhline(threshold, color="#d7191c", ls="--", lw=1.2,
                   label=f"threshold M = {data.threshold:g} m² = {threshold:g} mm² (selected {side})")
        ax.set_ylabel({"vad": "max VAD over the phase (mm²)", "ssd": "min SSD(K) over K (mm²)",
                       "vca": "min VWD - VAD over the phase (mm²)"}[data.selector], fontsize=9)
        ax.set_title(f"{data.action}, {data.phase}-condition phase: {data.selector.upper()} of {n} candidate features "
                     f"({int(chosen.sum())} conditions)", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[-1].set_xticks(x)
    axes[-1].set_xticklabels(pre.features, rotation=90, fontsize=7)
    axes[-1].set_xlabel("candidate feature", fontsize=9)
    _save_laid_out(fig, path)
    return pre, post


# ---------------------------------------------------------------------------------------------
# The tree replayed on a demonstration.
# ---------------------------------------------------------------------------------------------

@dataclass
class ReplaySeries:
    """What :func:`plot_replay` shows.

    Attributes:
        demonstration: the demonstration's label.
        actions: the actions, bottom to top (the y axis; ``none`` below them).
        t: sample times, s, shape (T,).
        person: the person's action at each sample as an index into ``actions``, -1 = unlabelled, shape (T,).
        tree: the tree's action at each sample as an index into ``actions``, -1 = none, shape (T,).
        success: whether the root returned SUCCESS at each sample, shape (T,).
        agreement: action -> the share of its samples in this demonstration at which the tree runs it.
        skipped: (action, time its segment starts, s) of every action the tree would skip.
    """

    demonstration: str
    actions: list[str]
    t: np.ndarray
    person: np.ndarray
    tree: np.ndarray
    success: np.ndarray
    agreement: dict[str, float]
    skipped: list[tuple[str, float]]


def replay_series(replay: DemonstrationReplay, actions: Sequence[str]) -> ReplaySeries:
    """The data of :func:`plot_replay` for one replayed demonstration."""
    order = list(actions) + [a for a in dict.fromkeys(replay.person) if a and a not in actions]
    index = {a: i for i, a in enumerate(order)}
    counts = replay.agreement_counts()
    return ReplaySeries(replay.demonstration, order, np.asarray(replay.t, float),
                        np.array([index.get(a, -1) for a in replay.person], int),
                        np.array([index.get(a, -1) for a in replay.tree], int),
                        np.asarray(replay.root == "SUCCESS", bool),
                        {a: agree / total for a, (agree, total) in counts.items() if total},
                        replay.skipped())


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The runs of True in ``mask``: (first, last) sample of each, in order."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(int), [0]))))
    return [(int(a), int(b) - 1) for a, b in zip(edges[0::2], edges[1::2])]


def plot_replay(replay: DemonstrationReplay, actions: Sequence[str], path: Path | str,
                title: str = "") -> ReplaySeries:
    """A PNG of one demonstration replayed: the person's action and the tree's choice over time, s.

    The samples where the tree runs another action than the person (or none while the person acts) are
    shaded red, those where the root returns SUCCESS green; skipped actions are named in the title.
    Returns the data drawn.
    """
    data = replay_series(replay, actions)
    height = 1.4 + 0.32 * (len(data.actions) + 1)
    fig, ax = plt.subplots(figsize=(11.0, height))
    labelled = data.person >= 0
    wrong = labelled & (data.tree != data.person)
    step = float(np.median(np.diff(data.t))) if data.t.size > 1 else 1.0
    for mask, colour, label in ((wrong, "#d7191c", "the tree runs another action"),
                                (data.success, "#1a9641", "root returns SUCCESS")):
        # one span per run of marked samples (not one per sample: hundreds of patches to draw)
        for k, (first, last) in enumerate(_runs(mask)):
            ax.axvspan(data.t[first] - step / 2, data.t[last] + step / 2, color=colour, alpha=0.18, lw=0,
                       label=label if k == 0 else None)
    ax.step(data.t, np.where(labelled, data.person, np.nan), where="mid", color="#404040", lw=5.0, alpha=0.45,
            label="the person's action (label)")
    ax.step(data.t, data.tree, where="mid", color="#2c7bb6", lw=1.6, label="the tree's choice")
    ax.set_yticks(range(-1, len(data.actions)))
    ax.set_yticklabels(["none", *data.actions], fontsize=8)
    ax.set_ylim(-1.6, len(data.actions) - 0.4)
    ax.set_xlabel("time in the demonstration (s)", fontsize=9)
    ax.tick_params(axis="x", labelsize=8)
    ax.grid(axis="x", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    worst = min(data.agreement.values()) if data.agreement else float("nan")
    skipped = ", ".join(dict.fromkeys(a for a, _ in data.skipped)) or "none"
    ax.set_title(title or f"{data.demonstration}: the tree replayed on the demonstration; lowest agreement "
                 f"{worst:.2f}, skipped: {skipped}", fontsize=10)
    _save_laid_out(fig, path)
    return data


# ---------------------------------------------------------------------------------------------
# A learned folder.
# ---------------------------------------------------------------------------------------------

@dataclass
class WrittenPlots:
    """What :func:`write_plots` wrote: the PNG files, and per action the data behind them."""

    files: list[Path] = field(default_factory=list)
    conditions: dict[str, list[ConditionSeries]] = field(default_factory=dict)
    criteria: dict[str, tuple[CriterionValues, CriterionValues]] = field(default_factory=dict)
    tree: list[DrawnNode] = field(default_factory=list)
    replay: dict[str, ReplaySeries] = field(default_factory=dict)


def write_plots(out_dir: Path | str, demos_dir: Path | str | None = None, target: Path | str | None = None,
                demonstrations: Sequence[Demonstration] | None = None,
                actions: Sequence[str] | None = None) -> WrittenPlots:
    """All pictures of a learned folder (``conditions.json``, ``report.json``, ``tree.xml``).

    Writes ``conditions_<action>.png`` and (for VAD, SSD, VCA) ``criteria_<action>.png`` for every
    action, and ``tree.png`` and ``replay_<participant>_<demo>.png`` (:func:`plot_replay`, one per
    demonstration) when there is a tree, into ``target`` (default ``out_dir``).

    Args:
        out_dir: the folder.
        demos_dir: the demonstrations (default: the files ``report.json`` lists).
        target: where to write.
        demonstrations: the demonstrations themselves (instead of reading them).
        actions: draw only these actions' pictures (default all); the tree is drawn either way.

    Raises:
        CorrectionError: a missing or malformed file, demonstrations that are not there, an unknown
            action.
    """
    out = Path(out_dir)
    target = Path(target) if target is not None else out
    target.mkdir(parents=True, exist_ok=True)
    report_path = out / REPORT_FILE
    try:
        report = json.loads(report_path.read_text())
        data = json.loads((out / CONDITIONS_FILE).read_text())
    except FileNotFoundError as err:
        raise CorrectionError(f"{err.filename}: no such file (plot a folder written by bt-learn learn)") from None
    except json.JSONDecodeError as err:
        raise CorrectionError(f"{out}: not valid JSON: {err}") from None
    config = config_from_report(report, str(report_path))
    demos = list(demonstrations) if demonstrations is not None else report_demonstrations(
        report, out, Path(demos_dir) if demos_dir else None, str(report_path))
    # the selector fitted as learning fitted it: the criteria drawn are its scores, by construction
    selection = select_conditions(demos, config) if config.selector in DEFAULT_THRESHOLDS else None
    shown = selection.recorded if selection is not None else align_actions(demos)
    conditions = parse_conditions(data, str(out / CONDITIONS_FILE), shown.actions, shown.feature_names)
    written = WrittenPlots()
    used = selection.selector.threshold_ if selection is not None else None  # type: ignore[union-attr]
    method = f"{config.selector.upper()}" + (f", M = {used:g} m²" if config.selector != "baseline" and used is not None
                                             else "")
    unknown = [a for a in actions or [] if a not in shown.actions]
    if unknown:
        raise CorrectionError(f"{out}: unknown action {unknown[0]!r}; the actions are {', '.join(shown.actions)}")
    for action in shown.actions:
        if actions and action not in actions:
            continue
        c = conditions[action]
        path = target / f"conditions_{_safe(action)}.png"
        written.conditions[action] = plot_conditions(
            shown, c, config.n_p, path, title=f"{action}: {len(c.pre)} pre- and {len(c.post)} post-conditions "
            f"over {len(shown.aligned[action].instances)} demonstrations ({method})")
        written.files.append(path)
        if selection is not None:
            pair = []
            for phase in ("pre", "post"):
                values = criterion_values(selection, action, phase)
                chosen = getattr(c, phase)
                values.conditions = np.array([f in chosen for f in values.features], bool)
                pair.append(values)
            path = target / f"criteria_{_safe(action)}.png"
            written.criteria[action] = plot_criteria(pair[0], pair[1], path)  # type: ignore[assignment]
            written.files.append(path)
    if (out / "tree.xml").is_file():
        path = target / "tree.png"
        tree = from_xml((out / "tree.xml").read_text())
        written.tree = plot_tree(tree, path, title=f"Behavior Tree of {out.name} ({method})")
        written.files.append(path)
        for replayed in replay_recorded(tree, demos, shown.actions).demonstrations:
            path = target / f"replay_{_safe(replayed.demonstration)}.png"
            written.replay[replayed.demonstration] = plot_replay(replayed, shown.actions, path)
            written.files.append(path)
    return written


__all__ = [
    "ConditionSeries", "CriterionValues", "ReplaySeries", "WrittenPlots", "condition_series", "criterion_values",
    "plot_conditions", "plot_criteria", "plot_replay", "replay_series", "write_plots",
]
