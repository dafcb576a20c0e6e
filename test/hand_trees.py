"""Hand-written trees for the world tests: correct reactive backchained trees of both tasks, and broken ones.

A module of its own (not a conftest), so that test files import it by a unique name whatever folders pytest is given."""

from __future__ import annotations

from bt_learner_ros.bt.tree import Action, Condition, Control, Node


def rf(*children: Node) -> Control:
    return Control("ReactiveFallback", list(children))


def rs(*children: Node) -> Control:
    return Control("ReactiveSequence", list(children))


def _pick(obj: str, label: str, with_grasp: bool = True) -> Node:
    """Holding ``obj``: reach above it, then grasp (a backchained pair of subtrees)."""
    above = rs(Condition(f"d_hand_{obj}", 0.06, 0.10), Condition(f"dx_hand_{obj}", -0.02, 0.02),
               Condition(f"dy_hand_{obj}", -0.02, 0.02), Condition(f"dz_hand_{obj}", -0.10, -0.06))
    reached = rf(above, Action(f"Move-to-{label}"))
    return rs(reached, Action(f"Grasp-{label}")) if with_grasp else reached


def trash_tree(with_grasp: bool = True) -> Node:
    """The trash task as ILBERT-style backchaining builds it (ranges suited to the world's skills)."""
    held = rf(Condition("d_hand_trash", 0.0, 0.05), _pick("trash", "Trash", with_grasp))
    over_can = rs(Condition("d_trash_trashcan", 0.25, 0.37), Condition("dx_trash_trashcan", -0.04, 0.04),
                  Condition("dy_trash_trashcan", -0.04, 0.04))
    goal = rs(Condition("d_trash_trashcan", 0.0, 0.08), Condition("dz_trash_trashcan", -0.05, 0.0))
    return rf(goal, rs(rf(over_can, rs(held, Action("Move-to-Trashcan"))), Action("Drop-Trash")))


def lift_trash_tree() -> Node:
    """The trash task for the ``lift`` skill style: the reach ends at the grasp pose, so "held" is the hand
    at the grasp pose *and* the trash lifted off the table (its marker 3 cm + the 4 cm lift above it)."""
    at_grasp = rs(Condition("d_hand_trash", 0.025, 0.055), Condition("dz_hand_trash", -0.055, -0.025))
    lifted = Condition("dz_table_trash", 0.055, 1.0)
    held = rf(rs(at_grasp, lifted), rs(rf(at_grasp, Action("Move-to-Trash")), Action("Grasp-Trash")))
    over_can = rs(Condition("d_trash_trashcan", 0.25, 0.37), Condition("dx_trash_trashcan", -0.04, 0.04),
                  Condition("dy_trash_trashcan", -0.04, 0.04))
    goal = rs(Condition("d_trash_trashcan", 0.0, 0.08), Condition("dz_trash_trashcan", -0.05, 0.0))
    return rf(goal, rs(rf(over_can, rs(held, Action("Move-to-Trashcan"))), Action("Drop-Trash")))


def _stack(cube: str, base: str) -> tuple[Node, Node]:
    c, b = cube.capitalize(), base.capitalize()
    held = rf(Condition(f"d_hand_{cube}", 0.0, 0.05), _pick(cube, c))
    above = rs(Condition(f"d_{base}_{cube}", 0.07, 0.10), Condition(f"dx_{base}_{cube}", -0.01, 0.01),
               Condition(f"dy_{base}_{cube}", -0.01, 0.01))
    on = rs(Condition(f"d_{base}_{cube}", 0.04, 0.06), Condition(f"dz_{base}_{cube}", 0.04, 0.06),
            Condition(f"dx_{base}_{cube}", -0.015, 0.015), Condition(f"dy_{base}_{cube}", -0.015, 0.015))
    return on, rf(on, rs(rf(above, rs(held, Action(f"Move-{c}-to-{b}"))), Action(f"Place-{c}")))


def stacking_tree(order_ok: bool = True) -> Node:
    """Stacking: cube2 on cube1, then cube3 on cube2 (``order_ok=False``: cube3 goes first, on cube1's
    empty top -- a wrong tree: cube3's base is cube2, which is not stacked yet)."""
    on2, place2 = _stack("cube2", "cube1")
    on3, place3 = _stack("cube3", "cube2")
    steps = [place2, place3] if order_ok else [place3]
    return rf(rs(on2, on3), rs(*steps))
