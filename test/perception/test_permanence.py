"""Object permanence: an object hidden under another one put on it stays known, and moves with it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from bt_learner_ros.perception.config import PermanenceRule, load_camera, load_markers
from bt_learner_ros.perception.permanence import MOVER_REACH, REST_MOTION, ObjectPermanence
from bt_learner_ros.perception.pipeline import PerceptionPipeline
from bt_learner_ros.perception.webcam import SimulatedCamera
from bt_learner_ros.simulation.camera import replayed_scenes
from bt_learner_ros.simulation.tasks import get_task

REPO = Path(__file__).resolve().parents[2]
NAN = [np.nan] * 3
RULE = PermanenceRule(("hand",), footprint=0.03, height=0.07)


def test_a_cube_under_another_stays_put_while_the_hand_is_at_its_cover_and_moves_with_an_unheld_cover() -> None:
    # rows: hand, table (the reference), cube1, cube2; cube2 rests 5 cm over cube1, 1 cm off its centre
    hold = ObjectPermanence(("hand", "table", "cube1", "cube2"), RULE, reference_row=1)
    cube1, cube2 = np.array([0.10, 0.05, 0.025]), np.array([0.11, 0.05, 0.075])
    seen = np.array([True, True, False, True])
    # the hand has just put cube2 down (its grip point at cube2's): cube1, still held by the occlusion hold, is kept
    out = hold.update(np.array([cube2, [0, 0, 0], cube1, cube2]), seen)
    np.testing.assert_allclose(out[2], cube1)
    assert hold.covered == {2: 3}
    # the ordinary hold has run out (NaN), the hand is 30 cm away: still kept
    out = hold.update(np.array([[0.4, 0.05, 0.1], [0, 0, 0], NAN, cube2]), seen)
    np.testing.assert_allclose(out[2], cube1)
    # the stack is pushed 4 cm along x, no hand near: cube1 moves with its cover to (0.14, 0.05, 0.025)
    out = hold.update(np.array([[0.4, 0.05, 0.1], [0, 0, 0], NAN, cube2 + [0.04, 0, 0]]), seen)
    np.testing.assert_allclose(out[2], [0.14, 0.05, 0.025])
    # the hand within MOVER_REACH of cube2 (cube2 may be in its grasp) and cube2 lifted 1 cm: cube1 stays put
    hand = cube2 + [0.04, 0.0, 0.03]
    out = hold.update(np.array([hand, [0, 0, 0], NAN, cube2 + [0.04, 0, 0.01]]), seen)
    np.testing.assert_allclose(out[2], [0.14, 0.05, 0.025])
    # cube2 taken 8 cm higher (over the 7 cm the rule allows): nothing covers cube1 any more, it is unknown
    out = hold.update(np.array([hand, [0, 0, 0], NAN, cube2 + [0.04, 0, 0.08]]), seen)
    assert np.isnan(out[2]).all() and hold.covered == {}
    # the hand is never a cover; a cover 4 cm to the side (over the 3 cm footprint) is none either
    hold.reset()
    hold.update(np.array([cube1 + [0, 0, 0.05], [0, 0, 0], cube1, [0.3, 0.0, 0.025]]), seen)
    assert hold.covered == {}
    hold.update(np.array([cube2, [0, 0, 0], cube1, cube1 + [0.04, 0, 0.05]]), seen)
    assert hold.covered == {}
    # seen again: its measurement, no longer kept
    out = hold.update(np.array([cube2, [0, 0, 0], cube1 + 0.001, cube2]), np.ones(4, bool))
    np.testing.assert_allclose(out[2], cube1 + 0.001)
    assert hold.covered == {}


def test_an_object_at_rest_stays_known_while_the_hand_is_away_from_it() -> None:
    # rows: hand, paper, cup; the paper seen twice at rest in the trashcan (2 mm apart), then hidden by the cup
    # carried past it 30 cm higher: kept beyond the ordinary hold while the hand stays farther than MOVER_REACH
    hold = ObjectPermanence(("hand", "paper", "cup"), RULE)
    paper, cup = np.array([0.35, 0.12, 0.03]), np.array([0.0, -0.05, 0.03])
    for shift in (0.0, 0.002):
        hold.update(np.array([[0.0, -0.3, 0.2], paper + shift, cup]), np.ones(3, bool))
    hidden = np.array([True, False, True])
    out = hold.update(np.array([paper + [0, 0, 0.3], NAN, paper + [0, 0, 0.3]]), hidden)
    np.testing.assert_allclose(out[1], paper + 0.002)
    assert hold.untouched == [1]
    # the hand comes to 8 cm of it: it may take the paper, which is unknown from then on
    out = hold.update(np.array([paper + [0, 0, 0.08], NAN, cup]), hidden)
    assert np.isnan(out[1]).all() and hold.untouched == []
    out = hold.update(np.array([paper + [0, 0, 0.3], NAN, cup]), hidden)
    assert np.isnan(out[1]).all()
    # an object last seen moving (3 cm between its last two sightings: carried, falling) is not kept
    moving = ObjectPermanence(("hand", "paper", "cup"), RULE)
    for shift in (0.0, 0.03):
        moving.update(np.array([[0.0, -0.3, 0.2], paper + shift, cup]), np.ones(3, bool))
    assert np.isnan(moving.update(np.array([[0.0, -0.3, 0.2], NAN, cup]), hidden)[1]).all()
    # nor while the hand is unseen (it might be at it)
    assert np.isnan(hold.update(np.array([NAN, NAN, cup]), np.array([False, False, True]))[1]).all()
    assert REST_MOTION == 0.01 and MOVER_REACH == 0.10


def test_an_object_last_read_off_its_rest_with_no_hand_near_is_kept_where_it_rested() -> None:
    # rows: hand, paper, cup; the paper seen twice at rest (1 mm apart), then once 1.4 cm off (its marker partly
    # covered by the cup carried past, the hand 30 cm away), then hidden: kept where it rested, not at the last
    # reading -- only the hand moves objects, and it never came near
    hold = ObjectPermanence(("hand", "paper", "cup"), RULE)
    paper, cup, far = np.array([0.35, 0.12, 0.03]), np.array([0.0, -0.05, 0.03]), np.array([0.35, -0.18, 0.25])
    for shift in (0.0, 0.001):
        hold.update(np.array([far, paper + shift, cup]), np.ones(3, bool))
    off = paper + [0.0, -0.009, 0.011]
    hold.update(np.array([far, off, cup]), np.ones(3, bool))
    hidden = np.array([True, False, True])
    out = hold.update(np.array([far, off, cup]), hidden)  # the occlusion hold's value: the last reading
    np.testing.assert_allclose(out[1], paper + 0.001)
    assert hold.untouched == [1]
    np.testing.assert_allclose(hold.update(np.array([far, NAN, cup]), hidden)[1], paper + 0.001)
    # the same readings with the hand within MOVER_REACH of the paper when it read off: it may have moved the
    # paper, which is unknown once the hold has run out
    near = ObjectPermanence(("hand", "paper", "cup"), RULE)
    for shift in (0.0, 0.001):
        near.update(np.array([far, paper + shift, cup]), np.ones(3, bool))
    near.update(np.array([paper + [0, 0, 0.05], off, cup]), np.ones(3, bool))
    assert np.isnan(near.update(np.array([far, NAN, cup]), hidden)[1]).all()
    # and after a move in no time nothing is known to be where it rested
    hold.reset()
    for shift in (0.0, 0.001):
        hold.update(np.array([far, paper + shift, cup]), np.ones(3, bool))
    hold.update(np.array([far, off, cup]), np.ones(3, bool))
    hold.moved_in_no_time()
    assert np.isnan(hold.update(np.array([far, NAN, cup]), hidden)[1]).all()


def test_a_chain_of_covers_is_resolved_from_the_top() -> None:
    # cube1 under cube2 under cube3, the ordinary hold out for both lower cubes: both kept from their last places
    hold = ObjectPermanence(("hand", "cube1", "cube2", "cube3"), RULE)
    places = np.array([[0.4, 0.0, 0.2], [0.0, 0.0, 0.025], [0.0, 0.0, 0.075], [0.0, 0.0, 0.125]])
    seen = np.array([True, False, False, True])
    hold.update(places, seen)
    out = hold.update(np.array([places[0], NAN, NAN, places[3]]), seen)
    np.testing.assert_allclose(out, places)
    assert hold.covered == {1: 2, 2: 3}


def test_stacked_cubes_stay_known_through_the_camera() -> None:
    # stacking, participant 0, demonstration 0, rendered by the simulated webcam: once cube2 is on cube1, cube1's
    # marker is covered; without the rule it is unknown after hold_time, with it perceived where it is
    task = get_task("stacking")
    camera = load_camera(REPO / "config" / "sim_camera.yaml")
    markers = load_markers(REPO / "config" / "sim_markers_stacking.yaml")
    assert markers.object_permanence == RULE
    scenes = replayed_scenes(task, 0, 0)
    cube1, cube2 = task.index("cube1"), task.index("cube2")
    rests = np.linalg.norm(scenes.positions[:, cube2] - scenes.positions[:, cube1] - [0, 0, 0.05], axis=1) < 0.005
    start = int(np.argmax(rests)) - 15  # 15 frames (0.5 s) before cube2 comes to rest on cube1
    frames = range(start, min(start + 60, len(scenes.t)))
    assert rests[frames[-1]]
    webcam = SimulatedCamera(camera, markers, task.object_names, seed=0)
    kept = PerceptionPipeline(markers, camera)
    plain = PerceptionPipeline(dataclasses.replace(markers, object_permanence=None), camera)
    for k in frames:
        image = webcam.render(scenes.positions[k], float(scenes.t[k]))
        result = kept.process(image, "bgr8", float(scenes.t[k]))
        without = plain.process(image, "bgr8", float(scenes.t[k]))
    assert not result.seen[cube1] and np.isnan(without.positions[cube1]).all()
    assert np.linalg.norm(result.positions[cube1] - scenes.positions[frames[-1], cube1]) < 0.005


def test_after_a_move_in_no_time_a_covered_object_follows_its_cover_and_an_untouched_one_is_unknown() -> None:
    # rows: hand, cube1, cube2, paper. cube2 rests on cube1 (covered), the paper was seen twice at rest; the hand
    # 8 cm from cube2 (it might hold it), 30 cm from the paper
    hold = ObjectPermanence(("hand", "cube1", "cube2", "paper"), RULE)
    cube1, cube2, paper = np.array([0.1, 0.0, 0.025]), np.array([0.1, 0.0, 0.075]), np.array([-0.3, 0.1, 0.03])
    hand = cube2 + [0.0, 0.0, 0.08]
    for _ in range(2):
        hold.update(np.array([hand, cube1, cube2, paper]), np.array([True, False, True, True]))
    hidden = np.array([True, False, True, False])
    out = hold.update(np.array([hand, NAN, cube2, NAN]), hidden)
    np.testing.assert_allclose(out[[1, 3]], [cube1, paper])
    # a disturbance shifts the stack 6 cm in no time: cube1 goes with cube2 although the hand is near; the
    # paper may have been moved too: unknown
    hold.moved_in_no_time()
    out = hold.update(np.array([hand + [0.06, 0, 0], NAN, cube2 + [0.06, 0, 0], NAN]), hidden)
    np.testing.assert_allclose(out[1], cube1 + [0.06, 0, 0])
    assert np.isnan(out[3]).all()
    # the next image as usual: the hand near cube2, cube1 stays put
    out = hold.update(np.array([hand + [0.06, 0, 0], NAN, cube2 + [0.07, 0, 0], NAN]), hidden)
    np.testing.assert_allclose(out[1], cube1 + [0.06, 0, 0])


def _carry(hold: ObjectPermanence, cube2: np.ndarray, grip: np.ndarray) -> None:
    """Two images, both markers seen, of the hand (row 0, its grip point ``grip`` over cube2's) carrying
    cube2 (row 2) 4 cm along x: from then on cube2 moves with the hand."""
    for step in range(2):
        hold.update(np.array([cube2 + grip + [0.04 * step, 0, 0], [0, 0, 0], cube2 + [0.04 * step, 0, 0]]),
                    np.ones(3, bool))


def test_a_carried_object_hidden_by_the_hand_moves_with_it_until_the_hand_goes_its_own_way() -> None:
    # rows: hand, table (the reference), cube2; the hand carries cube2 (its grip point 1 cm over cube2's centre)
    # 4 cm per image along x; cube2's marker then hidden: the hold's value (its last place) is replaced at once
    hold = ObjectPermanence(("hand", "table", "cube2"), RULE, reference_row=1)
    grip = np.array([0.0, 0.0, 0.01])
    cube2 = np.array([0.10, 0.05, 0.10])
    every = np.ones(3, bool)
    _carry(hold, cube2, grip)
    hidden = np.array([True, True, False])
    held = cube2 + [0.04, 0, 0]  # what the occlusion hold gives: the last place, 4 cm behind
    out = hold.update(np.array([cube2 + grip + [0.08, 0, 0], [0, 0, 0], held]), hidden)
    np.testing.assert_allclose(out[2], [0.18, 0.05, 0.10])
    assert hold.carried == {2: 0}
    # the hand stops (the tree halted it) and the hold runs out: still in the hand
    out = hold.update(np.array([cube2 + grip + [0.08, 0, 0], [0, 0, 0], NAN]), hidden)
    np.testing.assert_allclose(out[2], [0.18, 0.05, 0.10])
    # carried down 5 cm, then the hand rises 2 cm (over REST_MOTION above its lowest): it may have put cube2
    # down and be leaving it -- no longer kept at the hand (the hold's value stays; here none: unknown)
    out = hold.update(np.array([cube2 + grip + [0.08, 0, -0.05], [0, 0, 0], NAN]), hidden)
    np.testing.assert_allclose(out[2], [0.18, 0.05, 0.05])
    out = hold.update(np.array([cube2 + grip + [0.08, 0, -0.03], [0, 0, 0], NAN]), hidden)
    assert hold.carried == {} and np.isnan(out[2]).all()
    # the hand puts cube2 down and is seen moving away while cube2 is seen: no longer carried; hidden again
    # with the hand 20 cm above it, cube2 stays where it was put (untouched), not at the hand
    put = np.array([0.18, 0.05, 0.025])
    for up in (0.0, 0.05):
        hold.update(np.array([put + grip + [0, 0, up], [0, 0, 0], put]), every)
    assert hold.carried == {}
    out = hold.update(np.array([put + [0, 0, 0.2], [0, 0, 0], NAN]), hidden)
    np.testing.assert_allclose(out[2], put)
    assert hold.carried == {} and hold.untouched == [2]


def test_a_carried_object_hidden_while_the_hand_still_rises_in_its_arc_stays_in_the_hand() -> None:
    """Regression (stacking descend, seed 0, p05): cube3's marker hidden at 35 % of a carry, the hand still
    rising in the carry's arc. Taken for a put-down (the hand rising over its lowest point since), cube3 was
    left to the hold, 8 cm behind the hand: the tree halted the carry mid-arc and never restarted it. A
    put-down needs the hand to stop first; this one never does."""
    hold = ObjectPermanence(("hand", "table", "cube2"), RULE, reference_row=1)
    grip = np.array([0.0, 0.0, 0.01])
    cube2 = np.array([0.10, 0.05, 0.10])
    _carry(hold, cube2, grip)
    hidden = np.array([True, True, False])
    for step in range(2, 6):  # on along x, and 2 cm higher each image: never at rest
        hand = cube2 + grip + [0.04 * step, 0, 0.02 * (step - 1)]
        out = hold.update(np.array([hand, [0, 0, 0], cube2 + [0.04, 0, 0]]), hidden)  # the hold's last place
        np.testing.assert_allclose(out[2], hand - grip)
        assert hold.carried == {2: 0}


def test_an_object_beside_a_resting_hand_is_not_carried_and_a_move_in_no_time_takes_one_from_the_hand() -> None:
    hold = ObjectPermanence(("hand", "table", "cube2"), RULE, reference_row=1)
    cube2, grip = np.array([0.10, 0.05, 0.025]), np.array([0.0, 0.0, 0.01])
    every, hidden = np.ones(3, bool), np.array([True, True, False])
    # both at rest, 1 cm apart (the hand about to grasp): hidden, then the hand moves 6 cm -- cube2 stays behind
    # (the hand within MOVER_REACH: not untouched either, so unknown once the hold has run out)
    for _ in range(2):
        hold.update(np.array([cube2 + grip, [0, 0, 0], cube2]), every)
    out = hold.update(np.array([cube2 + grip + [0.06, 0, 0], [0, 0, 0], NAN]), hidden)
    assert hold.carried == {} and np.isnan(out[2]).all()
    # carried (moved 3 cm with the hand), then a disturbance: unknown, not at the hand
    hold.reset()
    for step in range(2):
        hold.update(np.array([cube2 + grip + [0.03 * step, 0, 0], [0, 0, 0], cube2 + [0.03 * step, 0, 0]]), every)
    hold.moved_in_no_time()
    out = hold.update(np.array([cube2 + grip + [0.06, 0, 0], [0, 0, 0], NAN]), hidden)
    assert hold.carried == {} and np.isnan(out[2]).all()


def test_a_hidden_hand_carrying_a_seen_cube_moves_with_it_and_is_left_to_the_hold_once_the_cube_rests() -> None:
    # rows: hand, table (the reference), cube2; the hand carries cube2 (its grip point 1 cm over cube2's centre)
    # 4 cm per image along x, then the hand's marker is hidden: the hold's value (its last place, 4 cm behind)
    # is replaced by cube2's point plus the grip
    hold = ObjectPermanence(("hand", "table", "cube2"), RULE, reference_row=1)
    grip = np.array([0.0, 0.0, 0.01])
    cube2 = np.array([0.10, 0.05, 0.10])
    _carry(hold, cube2, grip)
    hand_hidden = np.array([False, True, True])
    held = cube2 + grip + [0.04, 0, 0]  # the hold's last place of the hand
    out = hold.update(np.array([held, [0, 0, 0], cube2 + [0.08, 0, 0]]), hand_hidden)
    np.testing.assert_allclose(out[0], [0.18, 0.05, 0.11])
    assert hold.carrying == {0: 2}
    # cube2 comes to rest (moved 2 mm): it says nothing of the hand, which may have let go -- the hold's value
    out = hold.update(np.array([held, [0, 0, 0], cube2 + [0.082, 0, 0]]), hand_hidden)
    np.testing.assert_allclose(out[0], held)
    assert hold.carrying == {}
    # a disturbance moved things in no time: not kept at the cube either
    hold.reset()
    _carry(hold, cube2, grip)
    hold.moved_in_no_time()
    out = hold.update(np.array([held, [0, 0, 0], cube2 + [0.08, 0, 0]]), hand_hidden)
    np.testing.assert_allclose(out[0], held)
    assert hold.carrying == {}
