"""The world editor's logic (app/web/editor/state.py, editor_problems.py): every operation,
undo and redo, unique landmark ids, snapping and joining, validation mapped to causes, and that
a world built with the operations validates, is reachable and trains."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.web.editor.draft import DEFAULT_CANVAS, Draft, EditWall, draft_of_world, fitted_bounds
from app.web.editor.problems import Cause, cause_of, highlights
from app.web.editor.state import JOIN_RADIUS, EditError, EditorState
from rlpr.training import TrainConfig, new_state, run_training
from sim.loading import WorldError, load_world, parse_world
from sim.validate import reachability

ROOM = [(1.0, 1.0), (7.0, 1.0), (7.0, 5.0), (1.0, 5.0)]


def room(state: EditorState | None = None) -> EditorState:
    """A closed 6 x 4 m room (walls 0..3), a goal in the top right, a start region bottom left."""
    state = state or EditorState()
    for a, b in zip(ROOM, ROOM[1:] + ROOM[:1], strict=True):
        state.add_wall(a, b)
    state.set_goal_rect((5.5, 3.5), (6.5, 4.5))
    state.add_start_rect((1.5, 1.5), (3.0, 3.0))
    return state


def wall_ends(state: EditorState) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    return [(w.start, w.end) for w in state.draft.walls]


# --- walls -----------------------------------------------------------------------------------


def test_add_wall_snaps_selects_and_numbers_landmarks() -> None:
    state = EditorState(snap_step=0.25)
    assert state.add_wall((0.13, 0.9), (3.1, 0.88)) == 0
    assert wall_ends(state) == [((0.25, 1.0), (3.0, 1.0))]
    assert state.selected == 0
    state.add_wall((5, 5), (6, 5))
    assert [w.landmark for w in state.draft.walls] == [0, 1]
    assert state.version == 2


def test_add_wall_refuses_a_zero_length_wall() -> None:
    state = EditorState(snap_step=1.0)
    with pytest.raises(EditError, match="two different points"):
        state.add_wall((2.1, 2.0), (1.9, 2.2))
    assert state.draft.walls == () and not state.can_undo


def test_wall_ends_join_nearby_ends_even_without_a_grid() -> None:
    state = EditorState(snap_step=None)
    state.add_wall((0.0, 0.0), (4.03, 0.01))
    state.add_wall((4.0 + JOIN_RADIUS * 0.9, 0.0), (4.11, 3.0))
    assert state.draft.walls[1].start == (4.03, 0.01)  # joined
    assert state.draft.walls[1].end == (4.11, 3.0)  # not snapped: no grid


def test_move_endpoint_and_whole_wall() -> None:
    state = EditorState()
    state.add_wall((0, 0), (2, 0))
    state.add_wall((5, 5), (5, 7))
    assert state.move_endpoint(0, "end", (2.9, 1.1)) == (3.0, 1.0)
    assert wall_ends(state)[0] == ((0.0, 0.0), (3.0, 1.0))
    assert state.move_endpoint(1, "start", (3.1, 0.9)) == (3.0, 1.0)  # joins wall 0's end
    state.move_wall(0, 1.1, -0.4)  # whole grid steps: (1.0, -0.5)
    assert wall_ends(state)[0] == ((1.0, -0.5), (4.0, 0.5))
    with pytest.raises(EditError, match="no wall 7"):
        state.move_wall(7, 1, 1)


def test_an_end_does_not_join_its_own_wall() -> None:
    state = room()
    state.add_wall((2, 2), (3, 2))
    state.move_endpoint(4, "end", (2.1, 2.0))  # would join its own start: snaps instead
    assert wall_ends(state)[4] == ((2.0, 2.0), (2.0, 2.0))
    (problem,) = state.problems()
    assert problem.cause == Cause("wall", 4) and "long" in problem.problem.expected


def test_select_and_delete_keep_the_selection_right() -> None:
    state = EditorState()
    for y in range(4):
        state.add_wall((0, y), (1, y))
    state.select(2)
    state.delete_wall(0)
    assert state.selected == 1 and state.draft.walls[1].start == (0.0, 2.0)
    state.delete_wall(1)
    assert state.selected is None
    state.select(None)
    with pytest.raises(EditError):
        state.select(5)


def test_landmark_ids_are_unique_and_editable() -> None:
    state = EditorState()
    for y in range(3):
        state.add_wall((0, y), (1, y))
    state.set_landmark(1, 42)
    with pytest.raises(EditError, match="taken by wall 1") as error:
        state.set_landmark(0, 42)
    assert "next free: 1" in str(error.value)
    for bad in (-1, 2**31, True, 1.5):
        with pytest.raises(EditError, match="landmark id"):
            state.set_landmark(0, bad)  # type: ignore[arg-type]
    state.add_wall((0, 5), (1, 5))
    assert [w.landmark for w in state.draft.walls] == [0, 42, 2, 1]  # next free id
    state.delete_wall(0)
    state.add_wall((0, 6), (1, 6))
    assert sorted(w.landmark for w in state.draft.walls) == [0, 1, 2, 42]


def test_landmarks_off_writes_null_ids_and_back_on_restores_them() -> None:
    state = room()
    state.set_landmarks(False)
    world = state.to_world()
    assert not world.landmarks and {w.landmark for w in world.walls} == {None}
    state.set_landmarks(True)
    assert [w.landmark for w in state.to_world().walls] == [0, 1, 2, 3]


# --- goal, start regions, test starts --------------------------------------------------------


def test_goal_rectangle_move_and_delete() -> None:
    state = EditorState()
    state.set_goal_rect((3.1, 4.1), (1.9, 2.9))  # any two opposite corners
    assert state.draft.goal == ((2.0, 3.0), (3.0, 3.0), (3.0, 4.0), (2.0, 4.0))
    state.move_goal(0.6, -0.1)
    assert state.draft.goal == ((2.5, 3.0), (3.5, 3.0), (3.5, 4.0), (2.5, 4.0))
    with pytest.raises(EditError, match="differ in x and in y"):
        state.set_goal_rect((1, 1), (1.05, 3))
    state.delete_goal()
    assert state.draft.goal is None
    with pytest.raises(EditError, match="no goal"):
        state.move_goal(1, 1)


def test_start_regions_add_move_delete() -> None:
    state = EditorState()
    assert state.add_start_rect((0, 0), (1, 1)) == 0
    assert state.add_start_rect((2, 2), (4, 3)) == 1
    state.move_start(1, 1.0, 0.25)
    assert state.draft.start_regions[1][0] == (3.0, 2.25)
    state.delete_start(0)
    assert len(state.draft.start_regions) == 1 and state.draft.start_regions[0][0] == (3.0, 2.25)
    with pytest.raises(EditError, match="no start region 3"):
        state.delete_start(3)


def test_copy_of_a_world_keeps_everything_and_renames() -> None:
    office = load_world("office")
    state = EditorState()
    state.load_copy(office)
    assert state.draft.name == "office-copy"
    copy = state.to_world()
    assert copy.model_dump(exclude={"name"}) == office.model_dump(exclude={"name"})
    state.clear_test_starts()
    assert state.to_world().test_starts == []
    assert state.undo() and len(state.draft.test_starts) == len(office.test_starts)


def test_copy_of_a_world_without_landmarks_gets_unique_ids() -> None:
    office = load_world("office").model_dump()
    office["landmarks"] = False
    for wall in office["walls"]:
        wall["landmark"] = None
    world = parse_world(json.dumps(office).encode(), "no-landmarks")
    draft = draft_of_world(world)
    ids = [w.landmark for w in draft.walls]
    assert len(set(ids)) == len(ids) == len(world.walls)
    state = EditorState(draft=draft)
    assert state.to_world().model_dump() == world.model_dump()


def test_new_world_empties_and_undo_brings_the_old_back() -> None:
    state = room()
    state.new_world()
    assert state.draft == Draft() and state.selected is None
    assert state.undo() and len(state.draft.walls) == 4


# --- bounds, name ----------------------------------------------------------------------------


def test_bounds_grow_to_fit_or_are_fixed() -> None:
    assert fitted_bounds(Draft()) == DEFAULT_CANVAS
    state = room()
    assert state.draft.bounds == (0.5, 0.5, 7.5, 5.5)
    state.add_wall((7, 5), (9.2, 5))
    assert state.draft.bounds == (0.5, 0.5, 10.0, 5.5)
    state.set_bounds(0, 0, 8, 6)
    causes = {p.cause for p in state.problems()}
    assert Cause("wall", 4) in causes  # its end lies outside the fixed bounds
    with pytest.raises(EditError, match="xmin < xmax"):
        state.set_bounds(3, 0, 1, 6)
    state.fit_bounds()
    assert state.problems() == []


def test_name_and_description() -> None:
    state = room()
    state.set_name("Not A Name")
    (problem,) = state.problems()
    assert problem.cause == Cause("name")
    state.set_name("lab-room")
    state.set_description("A room for the lab.")
    world = state.to_world()
    assert (world.name, world.description) == ("lab-room", "A room for the lab.")


# --- undo and redo ---------------------------------------------------------------------------


def test_undo_redo_walk_the_history() -> None:
    state = EditorState()
    drafts = [state.draft]
    for y in range(3):
        state.add_wall((0, y), (1, y))
        drafts.append(state.draft)
    assert state.undo() and state.draft is drafts[2]
    assert state.undo() and state.draft is drafts[1]
    assert state.redo() and state.draft is drafts[2]
    state.add_wall((5, 5), (6, 6))  # a new change drops the redo branch
    assert not state.can_redo and not state.redo()
    while state.undo():
        pass
    assert state.draft is drafts[0] and not state.can_undo


def test_history_is_bounded() -> None:
    state = EditorState(max_history=5)
    for y in range(12):
        state.add_wall((0, y), (1, y))
    undone = 0
    while state.undo():
        undone += 1
    assert undone == 5 and len(state.draft.walls) == 7


def test_a_gesture_is_one_undo_step_measured_from_its_start() -> None:
    state = EditorState()
    state.add_wall((0, 0), (2, 0))
    state.begin_gesture()
    for step in range(1, 6):  # drag updates: total offsets from where the drag began
        state.move_wall(0, 0.5 * step, 0.0)
    state.end_gesture()
    assert wall_ends(state) == [((2.5, 0.0), (4.5, 0.0))]
    assert state.undo() and wall_ends(state) == [((0.0, 0.0), (2.0, 0.0))]
    assert state.undo() and state.draft.walls == ()


def test_a_gesture_that_changes_nothing_leaves_no_undo_step() -> None:
    state = EditorState()
    state.add_wall((0, 0), (2, 0))
    state.begin_gesture()
    state.move_wall(0, 0.1, 0.1)  # less than half a grid step
    state.end_gesture()
    assert state.undo() and state.draft.walls == ()


def test_refused_operations_change_nothing() -> None:
    state = room()
    before, version = state.draft, state.version
    for refused in (lambda: state.add_wall((1, 1), (1.05, 1.05)),
                    lambda: state.set_landmark(0, 1),
                    lambda: state.move_start(4, 1, 1),
                    lambda: state.set_snap(0.0)):
        with pytest.raises(EditError):
            refused()
    assert state.draft is before and state.version == version


def test_snap_steps() -> None:
    state = EditorState(snap_step=0.1)
    assert state.snap((0.34, 0.26)) == (0.3, 0.3)
    state.set_snap(0.5)
    assert state.snap((1.26, -0.74)) == (1.5, -0.5)
    state.set_snap(None)
    assert state.snap((1.26, -0.74)) == (1.26, -0.74)
    with pytest.raises(EditError, match="point on the ground"):
        state.add_wall((float("nan"), 0), (1, 1))


# --- validation ------------------------------------------------------------------------------


@pytest.mark.parametrize(("location", "cause"), [
    ("walls[3]", Cause("wall", 3)), ("walls[12].end[0]", Cause("wall", 12)),
    ("walls", Cause("walls")), ("goal", Cause("goal")), ("goal[2]", Cause("goal")),
    ("start_regions[1][0]", Cause("start_region", 1)), ("start_regions", Cause("start_regions")),
    ("test_starts[4]", Cause("test_start", 4)), ("name", Cause("name")),
    ("bounds.xmax", Cause("bounds")), ("file", Cause("world")), ("", Cause("world")),
])
def test_cause_of_a_location(location: str, cause: Cause) -> None:
    assert cause_of(location) == cause


def test_problems_are_the_validators_messages_with_their_causes() -> None:
    state = EditorState()
    found = {p.cause: str(p.problem) for p in state.problems()}
    assert set(found) == {Cause("walls"), Cause("goal"), Cause("start_regions")}
    assert found[Cause("goal")] == "goal: expected this field (it is required), found nothing"
    room(state)
    assert state.problems() == []
    state.add_wall((4, 0.5), (4, 3))  # crosses wall 0
    (problem,) = state.problems()
    assert problem.cause == Cause("wall", 0) and problem.related_walls == (4,)
    with pytest.raises(WorldError) as error:  # the same problem the CLI reports for the file
        parse_world(json.dumps(state.draft.document()).encode(), "x.json")
    assert [str(p) for p in error.value.problems] == [str(problem.problem)]
    marks = highlights(state.problems())
    assert marks.walls == {0, 4} and not marks.goal


def test_an_unreachable_goal_is_blamed_on_the_start_region() -> None:
    state = room()
    state.add_wall((1, 3.25), (7, 3.25))  # a wall across the room, T-joined at both ends
    (problem,) = state.problems()
    assert problem.cause == Cause("start_region", 0)
    assert "unreachable" in problem.problem.found
    assert highlights([problem]).start_regions == {0}


def test_a_wall_through_the_goal_marks_the_wall_and_a_goal_outside_marks_the_goal() -> None:
    state = room()
    state.add_wall((6.0, 3.0), (6.0, 5.0))
    assert {p.cause for p in state.problems()} == {Cause("wall", 4)}
    state.undo()
    state.set_bounds(0, 0, 6, 6)
    causes = {p.cause for p in state.problems()}
    assert Cause("goal") in causes and highlights(state.problems()).goal


def test_problems_are_cached_per_draft() -> None:
    state = room()
    first = state.problems()
    assert state.problems() is first
    state.add_wall((2, 4), (3, 4))
    assert state.problems() is not first


# --- a world built by the operations trains --------------------------------------------------


def test_a_world_built_with_the_editor_is_reachable_and_trains() -> None:
    state = room()
    state.add_wall((4, 1), (4, 3.5))  # a half wall between start and goal
    state.set_name("edited-room")
    assert state.problems() == []
    world = state.to_world()
    assert world.walls[4] == world.walls[4].model_copy(
        update={"start": (4.0, 1.0), "end": (4.0, 3.5), "landmark": 4})
    reach = reachability(world)
    assert reach.reachable and reach.reached_share == 1.0
    config = TrainConfig(episodes=300, seed=3)
    trained = run_training(new_state(config, world))
    assert trained.episodes_done == 300 and len(trained.curve) == 3
    rows = trained.table.num_rows
    assert rows > 0
    assert np.isfinite(trained.table.values[:rows]).all()
    assert np.isfinite(trained.table.coarse).all()


def test_edit_wall_is_immutable() -> None:
    wall = EditWall((0.0, 0.0), (1.0, 0.0), 0)
    with pytest.raises(AttributeError):
        wall.landmark = 3  # type: ignore[misc]
