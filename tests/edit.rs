//! Undoable editing operations on the tree model.

use bt_builder::format::mdsl::{parse, print};
use bt_builder::tree::{Arg, Attributes, Call, Count, Editor, Guard, NodeId, NodeKind, Tree};

const TEXT: &str = "root {
    sequence {
        action [PickUp, \"cup\", \"table\", \"table_area\"]
        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]
    }
}
";

fn find(tree: &Tree, name: &str) -> NodeId {
    tree.ids()
        .find(|&id| tree.node(id).kind.call().is_some_and(|c| c.name == name))
        .unwrap_or_else(|| panic!("no node {name}"))
}

fn editor() -> Editor {
    Editor::new(parse(TEXT).unwrap())
}

#[test]
fn insert_move_wrap_unwrap_change_and_edit_are_undoable() {
    let mut ed = editor();
    let seq = ed.tree().children(ed.tree().main_root().unwrap())[0];
    let before = ed.tree().clone();

    let check = ed
        .insert(
            seq,
            1,
            NodeKind::Condition(Call::new(
                "VisualCheck",
                vec![Arg::Str("the cup is empty".into())],
            )),
        )
        .unwrap();
    assert_eq!(ed.tree().children(seq)[1], check);

    let flip = ed.wrap(check, NodeKind::Flip).unwrap();
    assert_eq!(ed.tree().children(seq)[1], flip);
    assert_eq!(ed.tree().children(flip), [check]);

    let pick = find(ed.tree(), "PickUp");
    ed.move_node(pick, seq, 3).unwrap();
    assert_eq!(*ed.tree().children(seq).last().unwrap(), pick);

    ed.change_kind(seq, NodeKind::Selector).unwrap();
    ed.change_kind(
        flip,
        NodeKind::Retry {
            attempts: Count::Exactly(3),
        },
    )
    .unwrap();
    ed.edit_call(pick, "PickUp", vec![Arg::Str("mug".into())])
        .unwrap();
    ed.set_attributes(
        pick,
        Attributes {
            while_: Some(Guard {
                call: Call::new("IsSafe", vec![]),
                succeed_on_abort: true,
            }),
            ..Attributes::default()
        },
    )
    .unwrap();
    let text = print(ed.tree());
    assert!(text.contains("selector {"), "{text}");
    assert!(text.contains("retry [3] {"), "{text}");
    assert!(
        text.contains("action [PickUp, \"mug\"] while(IsSafe) then succeed"),
        "{text}"
    );
    assert!(parse(&text).is_ok(), "edits keep the tree valid:\n{text}");

    let child = ed.unwrap(flip).unwrap();
    assert_eq!(child, check);

    // Undo everything: the tree comes back exactly, ids included.
    let mut undone = 0;
    while ed.undo() {
        undone += 1;
    }
    assert_eq!(undone, 8);
    assert_eq!(ed.tree(), &before);
    // Redo replays the same ids.
    while ed.redo() {}
    assert_eq!(ed.tree().children(seq)[0], check);
    assert_eq!(print(ed.tree()), {
        let mut e2 = editor();
        let s2 = e2.tree().children(e2.tree().main_root().unwrap())[0];
        let c2 = e2
            .insert(
                s2,
                1,
                NodeKind::Condition(Call::new(
                    "VisualCheck",
                    vec![Arg::Str("the cup is empty".into())],
                )),
            )
            .unwrap();
        let f2 = e2.wrap(c2, NodeKind::Flip).unwrap();
        let p2 = find(e2.tree(), "PickUp");
        e2.move_node(p2, s2, 3).unwrap();
        e2.change_kind(s2, NodeKind::Selector).unwrap();
        e2.change_kind(
            f2,
            NodeKind::Retry {
                attempts: Count::Exactly(3),
            },
        )
        .unwrap();
        e2.edit_call(p2, "PickUp", vec![Arg::Str("mug".into())])
            .unwrap();
        e2.set_attributes(
            p2,
            Attributes {
                while_: Some(Guard {
                    call: Call::new("IsSafe", vec![]),
                    succeed_on_abort: true,
                }),
                ..Attributes::default()
            },
        )
        .unwrap();
        e2.unwrap(f2).unwrap();
        print(e2.tree())
    });
}

#[test]
fn refused_edits_leave_the_tree_and_history_untouched() {
    let mut ed = editor();
    let root = ed.tree().main_root().unwrap();
    let seq = ed.tree().children(root)[0];
    let pick = find(ed.tree(), "PickUp");
    let before = ed.tree().clone();

    assert!(
        ed.insert(root, 0, NodeKind::Sequence).is_err(),
        "root already has a child"
    );
    assert!(
        ed.insert(pick, 0, NodeKind::Sequence).is_err(),
        "leaves take no children"
    );
    assert!(
        ed.move_node(seq, pick, 0).is_err(),
        "no moving under a leaf"
    );
    assert!(ed.move_node(root, seq, 0).is_err(), "roots stay roots");
    let flip = ed.wrap(pick, NodeKind::Flip).unwrap();
    assert!(
        ed.move_node(flip, pick, 0).is_err(),
        "no moving into its own subtree"
    );
    ed.undo();
    assert!(
        ed.change_kind(seq, NodeKind::Flip).is_err(),
        "a decorator cannot keep two children"
    );
    assert!(
        ed.change_kind(seq, NodeKind::Action(Call::new("X", vec![])))
            .is_err(),
        "a leaf cannot keep children"
    );
    assert!(ed.delete(root).is_err(), "the main root stays");
    assert!(
        ed.unwrap(seq).is_err(),
        "two children cannot replace one node"
    );
    assert!(ed
        .wrap(pick, NodeKind::Action(Call::new("X", vec![])))
        .is_err());
    assert!(ed.edit_call(seq, "X", vec![]).is_err());
    assert_eq!(ed.tree(), &before);
    assert!(
        ed.can_redo(),
        "refused edits do not clear the redo of the undone wrap"
    );
    assert_eq!(ed.undo_label(), None, "refused edits add nothing to undo");
}

#[test]
fn delete_and_reorder_among_siblings() {
    let mut ed = editor();
    let seq = ed.tree().children(ed.tree().main_root().unwrap())[0];
    let pick = find(ed.tree(), "PickUp");
    let throw = find(ed.tree(), "ThrowAway");
    // Index counts the children before the move: 2 puts PickUp after ThrowAway.
    ed.move_node(pick, seq, 2).unwrap();
    assert_eq!(ed.tree().children(seq), [throw, pick]);
    ed.move_node(pick, seq, 0).unwrap();
    assert_eq!(ed.tree().children(seq), [pick, throw]);
    ed.delete(throw).unwrap();
    assert_eq!(ed.tree().children(seq), [pick]);
    assert!(ed.tree().get(throw).is_none());
    ed.undo();
    assert_eq!(ed.tree().children(seq), [pick, throw]);
    // Ids are never reused, even after a delete.
    ed.delete(throw).unwrap();
    let new = ed
        .insert(
            seq,
            1,
            NodeKind::Wait {
                duration: Count::Exactly(5),
            },
        )
        .unwrap();
    assert_ne!(new, throw);
}

#[test]
fn replace_keeps_matched_ids_and_never_reuses_the_id_of_a_removed_node() {
    let mut ed = editor();
    let throw = find(ed.tree(), "ThrowAway");
    let pick = find(ed.tree(), "PickUp");
    // Replace by a tree without ThrowAway: its id must not come back for another node.
    let without = TEXT.replace(
        "        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n",
        "",
    );
    ed.replace("edit text", parse(&without).unwrap());
    assert_eq!(find(ed.tree(), "PickUp"), pick);
    assert!(ed.tree().get(throw).is_none());
    let seq = ed.tree().children(ed.tree().main_root().unwrap())[0];
    let added = ed
        .insert(seq, 1, NodeKind::Action(Call::new("Wave", vec![])))
        .unwrap();
    assert_ne!(added, throw, "an edit after a replace gets a fresh id");
    // Replacing again with a new node, after undoing back past the first replace, still gets fresh ids.
    assert!(ed.undo() && ed.undo());
    let with_new = TEXT.replace("[PickUp,", "[PickUp2,");
    ed.replace("edit text", parse(&with_new).unwrap());
    let renamed = find(ed.tree(), "PickUp2");
    assert_eq!(
        renamed, pick,
        "a changed call at the same place keeps its identity"
    );
    assert_eq!(find(ed.tree(), "ThrowAway"), throw);
    assert!(parse(&print(ed.tree())).unwrap().same_structure(ed.tree()));
}
