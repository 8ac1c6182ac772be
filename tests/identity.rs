//! Node identity survives a tree replacement: breakpoints, the selection and change marks follow nodes by
//! tree matching, not by their position in the new tree.

use bt_builder::format::mdsl::parse;
use bt_builder::scene::Scene;
use bt_builder::tree::{match_trees, Editor, NodeId, NodeKind, Tree};
use bt_builder::ui::graph::GraphEditor;
use bt_builder::ui::{changed_between, Document};
use std::collections::HashSet;

const TEXT: &str = "root {
    sequence {
        action [MoveTo, \"table_area\"]
        action [PickUp, \"cup\", \"table\", \"table_area\"]
        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]
    }
}
";

/// The text with one action inserted before PickUp.
fn inserted() -> String {
    TEXT.replace(
        "        action [PickUp,",
        "        action [Look, \"table\"]\n        action [PickUp,",
    )
}

fn document(text: &str) -> Document {
    let scene = Scene::load_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cafe")).unwrap();
    Document::new(scene, None, Some(text.to_string()))
}

/// The node whose call has this name, with its arguments as text.
fn by_call(tree: &Tree, name: &str) -> NodeId {
    tree.ids()
        .find(|&id| tree.node(id).kind.call().is_some_and(|c| c.name == name))
        .unwrap_or_else(|| panic!("no node {name}"))
}

fn call_of(tree: &Tree, id: NodeId) -> String {
    let c = tree
        .get(id)
        .and_then(|n| n.kind.call())
        .unwrap_or_else(|| panic!("{id} is not a call node"));
    let args: Vec<String> = c.args.iter().map(|a| a.to_string()).collect();
    format!("{} [{}]", c.name, args.join(", "))
}

/// The node at `index` among the main sequence's children.
fn seq_child(tree: &Tree, index: usize) -> NodeId {
    let seq = tree.children(tree.main_root().unwrap())[0];
    tree.children(seq)[index]
}

#[test]
fn a_breakpoint_stays_on_its_node_after_a_text_edit_inserts_a_sibling_before_it() {
    let mut doc = document(TEXT);
    let pick = by_call(doc.tree(), "PickUp");
    assert_eq!(seq_child(doc.tree(), 1), pick);
    // The app keeps breakpoints as a set of node ids.
    let breakpoints: HashSet<NodeId> = [pick].into();
    let before = call_of(doc.tree(), pick);

    doc.text = inserted();
    doc.text_changed();
    assert!(doc.text_error.is_none());
    let tree = doc.tree();
    assert_eq!(tree.len(), 6, "the edit parsed and replaced the tree");
    let bp = *breakpoints.iter().next().unwrap();
    assert_eq!(
        call_of(tree, bp),
        before,
        "the breakpoint is still on PickUp"
    );
    // The node now at the breakpoint's old index is the inserted one, and it has a new id.
    let at_old_index = seq_child(tree, 1);
    assert_eq!(call_of(tree, at_old_index), "Look [\"table\"]");
    assert_ne!(at_old_index, bp);
    assert_eq!(seq_child(tree, 2), bp);

    // Undo brings back the old tree with the same ids: the breakpoint is still on PickUp.
    assert!(doc.undo());
    assert_eq!(call_of(doc.tree(), bp), before);
}

#[test]
fn the_selection_follows_its_node_through_a_text_edit() {
    let mut doc = document(TEXT);
    let mut graph = GraphEditor::new();
    let throw = by_call(doc.tree(), "ThrowAway");
    graph.select(Some(throw));
    doc.text = inserted();
    doc.text_changed();
    let sel = graph.selected().unwrap();
    assert_eq!(
        call_of(doc.tree(), sel),
        "ThrowAway [\"cup\", \"trash_can\", \"trash_area\"]"
    );
    assert_eq!(seq_child(doc.tree(), 3), sel);
    // A node that was not there before never takes an id that named another node.
    let look = by_call(doc.tree(), "Look");
    let old = parse(TEXT).unwrap();
    assert!(look.0 as usize >= old.id_bound());
}

#[test]
fn file_open_of_a_changed_tree_keeps_ids_of_unchanged_nodes() {
    let mut ed = Editor::new(parse(TEXT).unwrap());
    let throw = by_call(ed.tree(), "ThrowAway");
    let moved = TEXT.replace("        action [MoveTo, \"table_area\"]\n", "");
    let moved = moved.replace(
        "        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n",
        "        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n        action [MoveTo, \"table_area\"]\n",
    );
    let move_to = by_call(ed.tree(), "MoveTo");
    ed.replace("open tree", parse(&moved).unwrap());
    assert_eq!(
        call_of(ed.tree(), throw),
        "ThrowAway [\"cup\", \"trash_can\", \"trash_area\"]"
    );
    assert_eq!(
        call_of(ed.tree(), move_to),
        "MoveTo [\"table_area\"]",
        "a moved leaf keeps its id"
    );
    assert_eq!(seq_child(ed.tree(), 2), move_to);
}

#[test]
fn inserting_one_action_marks_exactly_that_node() {
    let old = parse(TEXT).unwrap();
    let new = parse(&inserted()).unwrap();
    let marks = changed_between(&old, &new);
    let look = by_call(&new, "Look");
    assert_eq!(marks, [look].into(), "only the inserted node is marked");

    // Through the document, after the text edit replaced the tree.
    let mut doc = document(TEXT);
    doc.text = inserted();
    doc.text_changed();
    let look = by_call(doc.tree(), "Look");
    assert_eq!(doc.changed_nodes(), [look].into());
}

#[test]
fn changing_one_argument_marks_that_node_and_keeps_its_identity() {
    let mut doc = document(TEXT);
    let pick = by_call(doc.tree(), "PickUp");
    doc.text = TEXT.replace("[PickUp, \"cup\"", "[PickUp, \"mug\"");
    doc.text_changed();
    assert_eq!(
        call_of(doc.tree(), pick),
        "PickUp [\"mug\", \"table\", \"table_area\"]"
    );
    assert_eq!(doc.changed_nodes(), [pick].into());
}

#[test]
fn deleting_a_node_marks_its_parent_and_an_identical_tree_marks_nothing() {
    let old = parse(TEXT).unwrap();
    let same = parse(TEXT).unwrap();
    assert!(changed_between(&old, &same).is_empty());
    let fewer = parse(&TEXT.replace("        action [MoveTo, \"table_area\"]\n", "")).unwrap();
    let seq = fewer.children(fewer.main_root().unwrap())[0];
    assert_eq!(changed_between(&old, &fewer), [seq].into());
}

#[test]
fn a_thousand_node_tree_matches_a_copy_with_one_insertion() {
    // A sequence of 999 distinct actions under the root (1,000 nodes, plus the sequence).
    let mut text = String::from("root {\n    sequence {\n");
    for i in 0..998 {
        text.push_str(&format!("        action [Step, {i}]\n"));
    }
    text.push_str("    }\n}\n");
    let old = parse(&text).unwrap();
    assert_eq!(old.len(), 1000);
    let new_text = text.replace(
        "        action [Step, 500]\n",
        "        action [Extra]\n        action [Step, 500]\n",
    );
    let new = parse(&new_text).unwrap();
    let m = match_trees(&old, &new);
    assert_eq!(m.len(), 1000, "every old node is matched");
    for o in old.ids() {
        let n = m.new_of(o).unwrap();
        assert_eq!(m.old_of(n), Some(o));
        let (a, b) = (&old.node(o).kind, &new.node(n).kind);
        assert!(
            a.same_value(b),
            "{o} ({}) matched {n} ({})",
            a.label(),
            b.label()
        );
        if let NodeKind::Action(c) = a {
            assert_eq!(c.args, new.node(n).kind.call().unwrap().args);
        }
    }
    let extra = by_call(&new, "Extra");
    assert_eq!(m.old_of(extra), None);
    assert_eq!(changed_between(&old, &new), [extra].into());

    // Same with identical arguments everywhere: the alignment must still keep order.
    let same: String = (0..998).fold(String::from("root {\n    sequence {\n"), |mut s, _| {
        s.push_str("        action [Step, 1]\n");
        s
    }) + "    }\n}\n";
    let old = parse(&same).unwrap();
    let mut lines: Vec<&str> = same.lines().collect();
    lines.insert(300, "        action [Other, 2]");
    let new = parse(&(lines.join("\n") + "\n")).unwrap();
    let m = match_trees(&old, &new);
    assert_eq!(m.len(), 1000);
    let other = by_call(&new, "Other");
    assert_eq!(m.old_of(other), None);
    assert_eq!(changed_between(&old, &new), [other].into());
}

#[test]
fn wrapping_marks_the_wrapper_and_reordering_marks_the_moved_node() {
    let old = parse(TEXT).unwrap();
    let wrapped = parse(&TEXT.replace(
        "        action [PickUp, \"cup\", \"table\", \"table_area\"]\n",
        "        retry [3] {\n            action [PickUp, \"cup\", \"table\", \"table_area\"]\n        }\n",
    ))
    .unwrap();
    let retry = seq_child(&wrapped, 1);
    assert_eq!(changed_between(&old, &wrapped), [retry].into());

    // ThrowAway moved before PickUp: one of the two is out of order, and only it is marked.
    let swapped = parse(&TEXT.replace(
        "        action [PickUp, \"cup\", \"table\", \"table_area\"]\n        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n",
        "        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n        action [PickUp, \"cup\", \"table\", \"table_area\"]\n",
    ))
    .unwrap();
    let marks = changed_between(&old, &swapped);
    assert_eq!(marks.len(), 1, "{marks:?}");
    let m = match_trees(&old, &swapped);
    assert_eq!(m.len(), old.len(), "both swapped nodes keep their identity");
}

#[test]
fn compare_with_an_earlier_version_marks_all_differences_since_it() {
    let mut doc = document(TEXT);
    let v1 = doc.tree().clone();
    doc.text = inserted();
    doc.text_changed();
    let v2 = doc.tree().clone();
    doc.text = inserted().replace("[ThrowAway, \"cup\"", "[ThrowAway, \"mug\"");
    doc.text_changed();
    let throw = by_call(doc.tree(), "ThrowAway");
    let look = by_call(doc.tree(), "Look");
    assert_eq!(
        doc.changed_nodes(),
        [throw].into(),
        "against the last version"
    );
    doc.compare_with(v1);
    assert_eq!(
        doc.changed_nodes(),
        [look, throw].into(),
        "against version 1"
    );
    doc.compare_with(v2);
    assert_eq!(doc.changed_nodes(), [throw].into(), "against version 2");
}
