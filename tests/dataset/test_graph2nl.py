import math

import pytest

from roblm.dataset.graph2nl import Relation, graph2nl, relation, scene_graph, yaw_word


def test_relation_table_words_and_symbols():
    r = relation((0.0, 0.9, 0.0), (1.0, 0.5, 1.0), heading=0)
    assert r.distance == pytest.approx(math.sqrt(2 + 0.16))
    assert r.yaw == pytest.approx(45.0) and r.pitch < 0
    assert r.words() == ("close", "below", "right") and r.symbols() == "eni"
    # The paper's thresholds, upper bound inclusive.
    cases = [(5.01, "a"), (5.0, "b"), (4.0, "c"), (3.0, "d"), (2.0, "e"), (1.0, "f"), (0.5, "g"), (0.1, "h"), (0.0, "h")]
    assert [Relation(d, 0, 0).symbols()[0] for d, _ in cases] == [s for _, s in cases]
    assert [yaw_word(y) for y in (0, 44.9, 45, 134.9, 135, 224.9, 225, 314.9, 315)] == \
        ["front", "front", "right", "right", "back", "back", "left", "left", "front"]
    assert Relation(1, 0, 0.0).words()[1] == "above"
    # Heading turns the frame: facing +x (90), an object at +z is on the left.
    assert relation((0, 0, 0), (0, 0, 2), heading=90).words()[2] == "left"


def test_plate_scene_graph_text(builder, plate_traj):
    scene = builder.build(plate_traj)
    text = graph2nl(scene, "scene_graph", plate_traj.pddl_params, types=builder.types)
    # Hand-computed from the agent (-0.75, 0.90, 0.75) facing 0 deg:
    # Plate|-03.17|+00.88|+03.07: dx -2.42, dz 2.32 -> 3.35 m (reachable), bearing -46 deg (left), slightly below.
    # Plate|+03.69|+00.89|+01.86: dx 4.44, dz 1.11 -> 4.58 m (far), bearing 76 deg (right), below.
    assert text.startswith("[Kitchen= - reachable below left plate - reachable below front diningtable closer above left plate")
    assert "- far below right plate - far below right shelf next above back plate" in text
    sym = graph2nl(scene, "scene_graph", plate_traj.pddl_params, symbols=True, types=builder.types)
    assert sym.startswith("[Kitchen= - cnk plate - cnl diningtable fmk plate - bni plate")
    assert text.endswith("]") and len(sym) < len(text)


def test_modes(builder, plate_traj):
    scene = builder.build(plate_traj)
    assert graph2nl(scene, "none") == ""
    sk = graph2nl(scene, "scene_knowledge")
    assert sk.startswith("[Kitchen= apple, book, bowl") and "fridge" in sk
    full = graph2nl(scene, "full", symbols=True)
    # Fridge|-00.04|+00.00|+02.18: dx 0.71, dz 1.43, dy -0.90 -> 1.83 m close, front, below.
    assert "- enl fridge" in full
    with pytest.raises(ValueError, match="context mode"):
        graph2nl(scene, "everything")


def test_graph_uses_no_containment(builder, plate_traj):
    scene = builder.build(plate_traj)
    g = scene_graph(scene, builder.types)
    # Receptacle->object links come from type compatibility and distance alone, and plan-only objects are absent.
    assert all(g.edges[u, v]["rel"].distance <= 1.5 for u, v in g.edges if u != "agent")
    assert not any(scene.objects[n].from_plans for n in g.nodes if n != "agent")


def test_scene_graph_in_links_each_object_to_where_it_lies_without_its_own_plan(builder, plate_traj):
    """scene_graph_in: one receptacle link per object, the one it lies in as inferred without the trajectory's
    own plan (prepare's context); the mode refuses to run without that containment."""
    from roblm.dataset.prepare import context_texts
    scene = builder.build(plate_traj)
    lies_in = builder.build(plate_traj, own=False).containment
    assert any(scene.containment_source[o] == "own" for o in scene.containment)   # the plan says where some lie
    g = scene_graph(scene, builder.types, lies_in=lies_in)
    links = [(u, v) for u, v in g.edges if u != "agent"]
    assert links and all(lies_in[v] == u or scene.objects[lies_in[v]].from_plans for u, v in links)
    assert len({v for _, v in links}) == len(links)   # one receptacle per object
    text = graph2nl(scene, "scene_graph_in", plate_traj.pddl_params, types=builder.types, lies_in=lies_in)
    assert text == context_texts(builder, plate_traj)["context_scene_graph_in_words"]
    assert text != graph2nl(scene, "scene_graph", plate_traj.pddl_params, types=builder.types)
    with pytest.raises(ValueError, match="lies_in"):
        graph2nl(scene, "scene_graph_in", plate_traj.pddl_params)
