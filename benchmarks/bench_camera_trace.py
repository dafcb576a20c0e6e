"""One new-scene run through the camera, traced tick by tick (why does a tree livelock on perceived features?).

For one participant of a simulated dataset: its demonstrations are rendered and perceived
(:class:`~bt_learner_ros.evaluation.camera.CameraView`), the default learner learns from them, and its
tree runs in one new scene, undisturbed (or with the scene's disturbance: ``--perturbed``), on perceived
features (as ``bt-learn evaluate --camera``).
At every tick it prints the action(s) running, the conditions that failed with their perceived and exact
values, and the markers perception rejected (with the reason) or did not see; at the end, the run's
outcome and per object the share of ticks it was unseen or rejected. Before the run: the goal learned from
the perceived demonstrations against the one learned from the exact ones and, for every exact goal condition
the camera's goal lacks, its perceived and exact value at each demonstration's last labelled sample, and each
action's conditions side by side (camera | exact).

    scripts/with_env.sh python benchmarks/bench_camera_trace.py DATASET [--participant p01] [--scene 0]
        [--seed 0] [--max-ticks 400] [--quiet] [--perturbed]
"""

from __future__ import annotations

import argparse
import math
from collections import Counter
from dataclasses import replace

def main() -> None:  # noqa: PLR0915 - one linear script
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("--participant", default="p01")
    parser.add_argument("--scene", type=int, default=0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-ticks", type=int, default=400)
    parser.add_argument("--quiet", action="store_true", help="only the summary")
    parser.add_argument("--perturbed", action="store_true", help="with the scene's disturbance (the exec+p run)")
    args = parser.parse_args()

    from bt_learner_ros.bt import tree as tree_module
    from bt_learner_ros.bt.tree import count_nodes
    from bt_learner_ros.data.dataset import read_dataset
    from bt_learner_ros.evaluation.camera import CameraView, load_setup, perceived_demonstrations
    from bt_learner_ros.evaluation.methods import default_method
    from bt_learner_ros.evaluation.runner import _common_config, _definition_of, _participant_seed
    from bt_learner_ros.learning.pipeline import learn
    from bt_learner_ros.simulation.harness import run_simulated
    from bt_learner_ros.simulation.scenes import make_scenes, scene_world

    dataset = read_dataset(args.dataset)
    definition = _definition_of(dataset.task)
    setup = load_setup(definition.name)
    view = CameraView(setup, definition, _participant_seed(args.seed, args.participant))
    demos = perceived_demonstrations(view, dataset, args.participant)
    method = default_method()
    config = replace(_common_config(dataset.task, None, None, args.seed, None, None), selector=method.selector,
                     threshold=method.threshold, preselect=method.preselect)
    result = learn(demos, config, replay=False)
    exact_result = learn(dataset.of_participant(args.participant), config, replay=False)
    print(f"tree: {count_nodes(result.tree)} nodes (exact features: {count_nodes(exact_result.tree)})")
    goal = {c.feature: c for c in result.goal}
    recorded = dataset.of_participant(args.participant)
    print("goal (camera | exact):")
    for c in exact_result.goal + [c for c in result.goal if c.feature not in {e.feature for e in exact_result.goal}]:
        ours = goal.get(c.feature)
        text = f"[{ours.min:.4f}, {ours.max:.4f}]" if ours else "MISSING"
        print(f"  {c.feature:<20} camera {text:<18} exact [{c.min:.4f}, {c.max:.4f}]")
        if ours is None:
            column = definition.feature_names.index(c.feature)
            for seen, exact_demo in zip(demos, recorded):
                last = max(i for i, a in enumerate(exact_demo.actions) if a)
                print(f"      {exact_demo.name}: at its last labelled sample perceived "
                      f"{seen.values[last, column]:.4f}, exact {exact_demo.values[last, column]:.4f}, "
                      f"holds {c.holds(float(seen.values[last, column]))}")
    for action, conditions in result.conditions.items():
        exact = exact_result.conditions.get(action)
        for kind in ("pre", "post"):
            ours, theirs = getattr(conditions, kind), getattr(exact, kind) if exact is not None else {}
            for feature in sorted(set(ours) | set(theirs)):
                text = [f"[{r[0]:.4f}, {r[1]:.4f}]" if r else "-" for r in (ours.get(feature), theirs.get(feature))]
                print(f"  {action:<24} {kind:<4} {feature:<20} camera {text[0]:<18} exact {text[1]}")

    scene = make_scenes(definition, _participant_seed(args.seed, args.participant), args.scene + 1)[args.scene]
    world = scene_world(definition, scene)
    view.watch(world)
    names = definition.object_names
    ids = setup.markers.ids
    last: dict = {}
    perceive = view.perceive

    def traced_perceive(positions, t):  # noqa: ANN001, ANN202
        frame = perceive(positions, t)
        last["frame"] = frame
        return frame

    view.perceive = traced_perceive
    failed: list[tuple[str, float, float, float]] = []
    passed: list[tuple[str, float, float, float]] = []
    holds = tree_module.Condition.holds

    def traced_holds(self, value: float) -> bool:  # noqa: ANN001
        ok = holds(self, value)
        (passed if ok else failed).append((self.feature, self.min, self.max, value))
        return ok

    tree_module.Condition.holds = traced_holds
    step = world.step
    unseen, rejected_count, ticks = Counter(), Counter(), [0]

    def traced_step(dt: float) -> None:
        ticks[0] += 1
        exact = definition.layout.compute(world.positions)
        frame = last.get("frame")
        running = world._skill[0] if world._skill else "-"
        notes = []
        if frame is not None:
            for row, marker in enumerate(ids):
                if marker in frame.rejected:
                    rejected_count[names[row]] += 1
                    notes.append(f"{names[row]} rejected: {frame.rejected[marker]}")
                elif not frame.seen[row]:
                    unseen[names[row]] += 1
                    notes.append(f"{names[row]} unseen")
        if not args.quiet and ticks[0] <= args.max_ticks:
            held = names[world.held] if world.held is not None else "-"
            print(f"t={world.time:6.2f} run {running:<22} held {held:<8} started {len(world.started)}")
            for feature, low, high, value in dict.fromkeys(failed):
                index = definition.feature_names.index(feature)
                print(f"    fail {feature} in [{low:.4f}, {high:.4f}]: perceived {value:.4f} exact {exact[index]:.4f}")
            if running == "-":
                for feature, low, high, value in dict.fromkeys(passed):
                    index = definition.feature_names.index(feature)
                    print(f"    pass {feature} in [{low:.4f}, {high:.4f}]: perceived {value:.4f} "
                          f"exact {exact[index]:.4f}")
            for note in notes:
                print(f"    {note}")
        failed.clear()
        passed.clear()
        step(dt)

    world.step = traced_step
    kwargs = {"disturbance": scene.disturbance} if args.perturbed and scene.disturbance is not None else {}
    outcome = run_simulated(result.tree, world, tick_hz=10.0, success_rule="tree", **kwargs)
    print(f"\noutcome: success {outcome.success}, {outcome.reason}, {outcome.ticks} ticks, "
          f"{len(outcome.actions)} starts: {Counter(outcome.actions).most_common()}")
    print("per object, share of ticks unseen / rejected:")
    for name in names:
        share = (unseen[name] / max(ticks[0], 1), rejected_count[name] / max(ticks[0], 1))
        if any(s > 0 for s in share) or math.isnan(share[0]):
            print(f"  {name:<10} unseen {share[0]:.2f}  rejected {share[1]:.2f}")


if __name__ == "__main__":
    main()
