//! The graph editor widget driven through egui_kittest: layout, clicking, dragging, the context menu and
//! state colours. Graph nodes carry no AccessKit nodes, so the pointer is driven at the screen rectangles
//! the editor reports (`GraphEditor::node_rect`) and the results are read from the returned actions.

use bt_builder::appcore::TreeEdit;
use bt_builder::exec::State;
use bt_builder::tree::{Arg, Call, Count, Editor, Node, NodeId, NodeKind, Tree};
use bt_builder::ui::graph::{
    auto_collapse, best_fit_zoom, drop_target, fit_layout, shown_tree, state_color, tidy_layout,
    GraphAction, GraphEditor, GraphInput, FAILED, IDLE, RUNNING, SUCCEEDED,
};
use egui::{Event, Modifiers, PointerButton, Pos2, Rect, Vec2};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use std::collections::{HashMap, HashSet};

/// The ids of the sample tree's nodes.
#[derive(Debug, Clone, Copy)]
struct Ids {
    root: NodeId,
    seq: NodeId,
    pick: NodeId,
    holding: NodeId,
    retry: NodeId,
    place: NodeId,
}

/// root { sequence { action PickUp "cup"; condition IsHolding "cup"; retry [3] { action Place "cup" 2 } } }
fn sample() -> (Tree, Ids) {
    let mut t = Tree::new();
    let root = t.alloc(Node::new(NodeKind::Root { name: None }));
    t.add_root(root);
    let seq = t.alloc(Node::new(NodeKind::Sequence));
    t.attach(root, seq);
    let pick = t.alloc(Node::new(NodeKind::Action(Call::new(
        "PickUp",
        vec![Arg::Str("cup".into())],
    ))));
    t.attach(seq, pick);
    let holding = t.alloc(Node::new(NodeKind::Condition(Call::new(
        "IsHolding",
        vec![Arg::Str("cup".into())],
    ))));
    t.attach(seq, holding);
    let retry = t.alloc(Node::new(NodeKind::Retry {
        attempts: Count::Exactly(3),
    }));
    t.attach(seq, retry);
    let place = t.alloc(Node::new(NodeKind::Action(Call::new(
        "Place",
        vec![Arg::Str("cup".into()), Arg::Number(2.0)],
    ))));
    t.attach(retry, place);
    (
        t,
        Ids {
            root,
            seq,
            pick,
            holding,
            retry,
            place,
        },
    )
}

/// What the harness closure owns: the tree, the widget, its inputs and every action it returned.
struct Fixture {
    tree: Tree,
    editor: GraphEditor,
    states: HashMap<NodeId, State>,
    changed: HashSet<NodeId>,
    breakpoints: HashSet<NodeId>,
    findings: HashMap<NodeId, String>,
    names: Vec<String>,
    actions: Vec<GraphAction>,
}

impl Fixture {
    fn new(tree: Tree) -> Self {
        Fixture {
            tree,
            editor: GraphEditor::new(),
            states: HashMap::new(),
            changed: HashSet::new(),
            breakpoints: HashSet::new(),
            findings: HashMap::new(),
            names: vec!["Grasp".into(), "MoveTo".into()],
            actions: Vec::new(),
        }
    }

    fn rect(&self, id: NodeId) -> Rect {
        self.editor.node_rect(id).expect("node is laid out")
    }
}

fn harness(fixture: Fixture) -> Harness<'static, Fixture> {
    let mut h = Harness::builder()
        .with_size(Vec2::new(900.0, 560.0))
        .build_ui_state(
            |ui, f: &mut Fixture| {
                let states = &f.states;
                let state_of = |id: NodeId| states.get(&id).copied();
                let input = GraphInput {
                    tree: &f.tree,
                    states: &state_of,
                    changed: &f.changed,
                    breakpoints: &f.breakpoints,
                    findings: &f.findings,
                    names: &f.names,
                };
                let out = f.editor.show(ui, &input);
                f.actions.extend(out);
            },
            fixture,
        );
    // The graph view asks for a repaint every frame, so never `run()`: step a fixed number of frames.
    h.run_steps(4);
    h.state_mut().actions.clear();
    h
}

fn press(h: &Harness<'_, Fixture>, pos: Pos2, button: PointerButton, pressed: bool) {
    h.event(Event::PointerButton {
        pos,
        button,
        pressed,
        modifiers: Modifiers::NONE,
    });
}

/// Presses at `from`, moves there in a few steps and releases at `to`.
fn drag(h: &mut Harness<'_, Fixture>, from: Pos2, to: Pos2) {
    h.hover_at(from);
    h.run_steps(1);
    h.drag_at(from);
    h.run_steps(1);
    for i in 1..=5 {
        h.hover_at(from + (to - from) * (i as f32 / 5.0));
        h.run_steps(1);
    }
    h.drop_at(to);
    h.run_steps(2);
}

/// Writes the current frame to `$BT_UI_GRAPH_PNG_DIR/<name>.png` when that variable is set (for looking
/// at the widget; nothing is compared).
fn save_png(h: &mut Harness<'_, Fixture>, name: &str) {
    if let Ok(dir) = std::env::var("BT_UI_GRAPH_PNG_DIR") {
        let img = h.render().expect("wgpu render");
        img.save(std::path::Path::new(&dir).join(format!("{name}.png")))
            .expect("write png");
    }
}

fn moves(f: &Fixture) -> Vec<GraphAction> {
    f.actions
        .iter()
        .filter(|a| matches!(a, GraphAction::Edit(TreeEdit::Move { .. })))
        .cloned()
        .collect()
}

#[test]
fn tidy_layout_keeps_child_order_and_puts_parents_above() {
    let (tree, ids) = sample();
    let rects = tidy_layout(&tree, |_| Vec2::new(80.0, 30.0));
    let seq_kids = [ids.pick, ids.holding, ids.retry];
    for w in seq_kids.windows(2) {
        assert!(
            rects[&w[0]].right() < rects[&w[1]].left(),
            "children overlap or are out of order"
        );
    }
    for (parent, child) in [
        (ids.root, ids.seq),
        (ids.seq, ids.pick),
        (ids.retry, ids.place),
    ] {
        assert!(rects[&parent].bottom() < rects[&child].top());
    }
    // A parent is centred over its first and last child.
    let mid = (rects[&ids.pick].center().x + rects[&ids.retry].center().x) / 2.0;
    assert!((rects[&ids.seq].center().x - mid).abs() < 0.5);
    // A lone child sits straight under its parent.
    assert!((rects[&ids.retry].center().x - rects[&ids.place].center().x).abs() < 0.5);
}

#[test]
fn tidy_layout_puts_the_main_root_first() {
    let mut t = Tree::new();
    let named = t.alloc(Node::new(NodeKind::Root {
        name: Some("Sub".into()),
    }));
    t.add_root(named);
    let w = t.alloc(Node::new(NodeKind::Wait {
        duration: Count::Exactly(5),
    }));
    t.attach(named, w);
    let main = t.alloc(Node::new(NodeKind::Root { name: None }));
    t.add_root(main);
    let b = t.alloc(Node::new(NodeKind::Branch {
        reference: "Sub".into(),
    }));
    t.attach(main, b);
    let rects = tidy_layout(&t, |_| Vec2::new(60.0, 24.0));
    assert!(rects[&main].right() < rects[&named].left());
    assert_eq!(rects[&main].top(), rects[&named].top());
}

#[test]
fn the_widget_lays_out_in_child_order_with_parents_above() {
    let (tree, ids) = sample();
    let h = harness(Fixture::new(tree));
    let f = h.state();
    let r = |id| f.rect(id);
    assert!(r(ids.pick).right() < r(ids.holding).left());
    assert!(r(ids.holding).right() < r(ids.retry).left());
    assert!(r(ids.root).bottom() < r(ids.seq).top());
    assert!(r(ids.seq).bottom() < r(ids.pick).top());
    assert!(r(ids.retry).bottom() < r(ids.place).top());
    // The first frame fits the tree into the view.
    let screen = Rect::from_min_size(Pos2::ZERO, Vec2::new(900.0, 560.0));
    for id in [ids.root, ids.pick, ids.retry, ids.place] {
        assert!(screen.contains_rect(r(id)), "{id} is outside the view");
    }
    // Wider text makes a wider box: "IsHolding" with its argument is wider than "retry [3]".
    assert!(r(ids.holding).width() > r(ids.retry).width());
}

#[test]
fn clicking_a_node_selects_it() {
    let (tree, ids) = sample();
    let mut h = harness(Fixture::new(tree));
    let c = h.state().rect(ids.holding).center();
    h.hover_at(c);
    press(&h, c, PointerButton::Primary, true);
    press(&h, c, PointerButton::Primary, false);
    h.run_steps(2);
    assert_eq!(h.state().actions, vec![GraphAction::Select(ids.holding)]);
    assert_eq!(h.state().editor.selected(), Some(ids.holding));

    // Clicking empty canvas clears the selection without an action.
    h.state_mut().actions.clear();
    let empty = Pos2::new(20.0, 540.0);
    assert_eq!(h.state().editor.node_at(empty), None);
    h.hover_at(empty);
    press(&h, empty, PointerButton::Primary, true);
    press(&h, empty, PointerButton::Primary, false);
    h.run_steps(2);
    assert!(h.state().actions.is_empty());
    assert_eq!(h.state().editor.selected(), None);
}

#[test]
fn dragging_the_second_child_left_of_the_first_moves_it_to_index_0() {
    let (tree, ids) = sample();
    let mut h = harness(Fixture::new(tree));
    let from = h.state().rect(ids.holding).center();
    let first = h.state().rect(ids.pick);
    let to = Pos2::new(first.left() + 4.0, first.center().y);
    if std::env::var("BT_UI_GRAPH_PNG_DIR").is_ok() {
        // Stop half-way through a second drag to look at the drop feedback; release where it started.
        h.hover_at(from);
        h.drag_at(from);
        h.run_steps(2);
        for i in 1..=5 {
            h.hover_at(from + (to - from) * (i as f32 / 5.0));
            h.run_steps(1);
        }
        save_png(&mut h, "dragging");
        h.hover_at(from);
        h.run_steps(1);
        h.drop_at(from);
        h.run_steps(2);
        assert!(moves(h.state()).is_empty());
    }
    drag(&mut h, from, to);
    assert_eq!(
        moves(h.state()),
        vec![GraphAction::Edit(TreeEdit::Move {
            node: ids.holding,
            parent: ids.seq,
            index: 0
        })]
    );
    // The action is what Editor::move_node expects: applying it swaps the two children.
    let mut ed = Editor::new(h.state().tree.clone());
    ed.move_node(ids.holding, ids.seq, 0).unwrap();
    assert_eq!(
        ed.tree().children(ids.seq),
        &[ids.holding, ids.pick, ids.retry]
    );

    // Once the app applies it, the layout follows the new order.
    h.state_mut().tree = ed.tree().clone();
    h.run_steps(2);
    let f = h.state();
    assert!(f.rect(ids.holding).right() < f.rect(ids.pick).left());
}

#[test]
fn dragging_right_of_the_last_child_and_onto_a_composite() {
    let (tree, ids) = sample();
    let mut h = harness(Fixture::new(tree));
    // Right half of the last child: after it (index 3 in before-the-move counting).
    let from = h.state().rect(ids.pick).center();
    let last = h.state().rect(ids.retry);
    drag(&mut h, from, Pos2::new(last.right() - 3.0, last.center().y));
    assert_eq!(
        moves(h.state()),
        vec![GraphAction::Edit(TreeEdit::Move {
            node: ids.pick,
            parent: ids.seq,
            index: 3
        })]
    );

    // Onto the sequence itself: the node from under the retry becomes its last child.
    h.state_mut().actions.clear();
    let from = h.state().rect(ids.place).center();
    let to = h.state().rect(ids.seq).center();
    drag(&mut h, from, to);
    assert_eq!(
        moves(h.state()),
        vec![GraphAction::Edit(TreeEdit::Move {
            node: ids.place,
            parent: ids.seq,
            index: 3
        })]
    );
}

#[test]
fn a_drop_on_empty_canvas_snaps_back() {
    let (tree, ids) = sample();
    let mut h = harness(Fixture::new(tree));
    let before = h.state().rect(ids.holding);
    drag(&mut h, before.center(), Pos2::new(30.0, 530.0));
    assert!(moves(h.state()).is_empty());
    h.run_steps(2);
    let after = h.state().rect(ids.holding);
    assert!((after.center() - before.center()).length() < 0.5);
}

#[test]
fn dragging_empty_canvas_pans_and_the_view_is_not_refit() {
    let (tree, ids) = sample();
    let mut h = harness(Fixture::new(tree));
    let before = h.state().rect(ids.seq).center();
    drag(&mut h, Pos2::new(30.0, 530.0), Pos2::new(90.0, 500.0));
    h.run_steps(3);
    let after = h.state().rect(ids.seq).center();
    let d = after - before;
    assert!(
        (d - Vec2::new(60.0, -30.0)).length() < 2.0,
        "moved by {d:?}"
    );
    assert!(h.state().actions.is_empty());

    // fit() recentres once.
    h.state_mut().editor.fit();
    h.run_steps(2);
    let refit = h.state().rect(ids.seq).center();
    assert!((refit - before).length() < 1.0);
}

#[test]
fn right_click_delete_yields_delete() {
    let (tree, ids) = sample();
    let mut h = harness(Fixture::new(tree));
    let c = h.state().rect(ids.holding).center();
    h.hover_at(c);
    press(&h, c, PointerButton::Secondary, true);
    press(&h, c, PointerButton::Secondary, false);
    h.run_steps(3);
    assert!(h.query_by_label("Set breakpoint").is_some());
    assert!(h.query_by_label_contains("Wrap in").is_some());
    // A leaf cannot take children, so it offers no "Add ..." entries.
    assert!(h.query_by_label_contains("Add action").is_none());
    save_png(&mut h, "menu");
    h.get_by_label("Delete").click();
    h.run_steps(3);
    let f = h.state();
    assert!(f
        .actions
        .contains(&GraphAction::Edit(TreeEdit::Delete(ids.holding))));
    assert_eq!(f.actions.first(), Some(&GraphAction::Select(ids.holding)));
    assert!(h.query_by_label("Delete").is_none(), "the menu closes");
}

#[test]
fn context_menu_adds_an_action_from_the_scene_names() {
    let (tree, ids) = sample();
    let mut h = harness(Fixture::new(tree));
    let c = h.state().rect(ids.seq).center();
    h.hover_at(c);
    press(&h, c, PointerButton::Secondary, true);
    press(&h, c, PointerButton::Secondary, false);
    h.run_steps(3);
    // The main root cannot be deleted, the sequence can; its menu has the "Add" submenus.
    h.get_by_label_contains("Add action").hover();
    h.run_steps(3);
    save_png(&mut h, "submenu");
    h.get_by_label("MoveTo").click();
    h.run_steps(3);
    assert!(h
        .state()
        .actions
        .contains(&GraphAction::Edit(TreeEdit::Insert {
            parent: ids.seq,
            index: 3,
            kind: NodeKind::Action(Call::new("MoveTo", vec![])),
        })));
}

#[test]
fn context_menu_wraps_changes_kind_and_toggles_breakpoints() {
    let (tree, ids) = sample();
    let mut h = harness(Fixture::new(tree));
    let open_menu = |h: &mut Harness<'_, Fixture>, id: NodeId| {
        let c = h.state().rect(id).center();
        h.hover_at(c);
        press(h, c, PointerButton::Secondary, true);
        press(h, c, PointerButton::Secondary, false);
        h.run_steps(3);
    };
    open_menu(&mut h, ids.pick);
    h.get_by_label_contains("Wrap in").hover();
    h.run_steps(3);
    h.get_by_label("flip").click();
    h.run_steps(3);
    assert!(h
        .state()
        .actions
        .contains(&GraphAction::Edit(TreeEdit::Wrap {
            node: ids.pick,
            kind: NodeKind::Flip
        })));

    open_menu(&mut h, ids.seq);
    h.get_by_label_contains("Change kind").hover();
    h.run_steps(3);
    h.get_by_label("selector").click();
    h.run_steps(3);
    assert!(h
        .state()
        .actions
        .contains(&GraphAction::Edit(TreeEdit::ChangeKind {
            node: ids.seq,
            kind: NodeKind::Selector
        })));

    open_menu(&mut h, ids.retry);
    assert!(h.query_by_label("Unwrap").is_some());
    h.get_by_label("Set breakpoint").click();
    h.run_steps(3);
    assert!(h
        .state()
        .actions
        .contains(&GraphAction::ToggleBreakpoint(ids.retry)));

    // The main root offers neither delete nor wrap.
    open_menu(&mut h, ids.root);
    assert!(h.query_by_label("Delete").is_none());
    assert!(h.query_by_label_contains("Wrap in").is_none());
}

#[test]
fn drop_targets_follow_the_shape_rules() {
    let (tree, ids) = sample();
    let rects = tidy_layout(&tree, |_| Vec2::new(80.0, 30.0));
    let at = |id: NodeId, dx: f32| rects[&id].center() + Vec2::new(dx, 0.0);
    // Onto a full decorator (the retry already has its child): beside it, by which half was hit.
    assert_eq!(
        drop_target(&tree, &rects, ids.pick, at(ids.retry, 10.0)),
        Some((ids.seq, 3))
    );
    assert_eq!(
        drop_target(&tree, &rects, ids.pick, at(ids.retry, -10.0)),
        Some((ids.seq, 2))
    );
    // Into its own subtree: no.
    assert_eq!(
        drop_target(&tree, &rects, ids.retry, at(ids.place, 0.0)),
        None
    );
    // Roots never move.
    assert_eq!(
        drop_target(&tree, &rects, ids.root, at(ids.pick, 0.0)),
        None
    );
    // Onto itself, or just beside itself: nothing changes.
    assert_eq!(
        drop_target(&tree, &rects, ids.holding, at(ids.holding, 0.0)),
        None
    );
    assert_eq!(
        drop_target(&tree, &rects, ids.holding, at(ids.pick, 30.0)),
        None
    );
    // In the gap between the second and third child: index 2 (before-the-move counting).
    let gap = Pos2::new(
        (rects[&ids.holding].right() + rects[&ids.retry].left()) / 2.0,
        rects[&ids.holding].center().y,
    );
    assert_eq!(
        drop_target(&tree, &rects, ids.pick, gap),
        Some((ids.seq, 2))
    );
    // Onto a leaf under a decorator: its parent takes no second child.
    assert_eq!(
        drop_target(&tree, &rects, ids.pick, at(ids.place, -20.0)),
        None
    );
}

#[test]
fn state_colours_are_distinct_and_idle_is_grey() {
    assert_eq!(state_color(None), IDLE);
    assert_eq!(state_color(Some(State::Ready)), IDLE);
    assert_eq!(state_color(Some(State::Running)), RUNNING);
    assert_eq!(state_color(Some(State::Succeeded)), SUCCEEDED);
    assert_eq!(state_color(Some(State::Failed)), FAILED);
    let all = [IDLE, RUNNING, SUCCEEDED, FAILED];
    for (i, a) in all.iter().enumerate() {
        for b in &all[i + 1..] {
            assert_ne!(a, b);
        }
    }
    let [r, g, b, _] = IDLE.to_array();
    assert!(r.abs_diff(g) < 12 && g.abs_diff(b) < 12, "idle is a grey");
    assert!(SUCCEEDED.g() > SUCCEEDED.r() && FAILED.r() > FAILED.g());
    assert!(RUNNING.r() > 200 && RUNNING.g() > 150 && RUNNING.b() < 60);
}

/// Renders through wgpu (lavapipe here) and reads the fill colour inside the boxes.
#[test]
fn rendered_fill_follows_the_live_state() {
    let (tree, ids) = sample();
    let mut f = Fixture::new(tree);
    f.states.insert(ids.pick, State::Running);
    f.states.insert(ids.holding, State::Succeeded);
    f.states.insert(ids.place, State::Failed);
    f.changed.insert(ids.retry);
    f.breakpoints.insert(ids.pick);
    f.findings
        .insert(ids.place, "Place needs a free surface".into());
    let mut h = harness(f);
    h.run_steps(2);
    save_png(&mut h, "states");
    let img = h.render().expect("wgpu render");
    let ppp = 1.0; // the harness's pixels per point
    let sample_at = |id: NodeId| {
        let r = h.state().rect(id);
        // Inside the border, left of the centred text.
        let p = Pos2::new(r.left() + 4.0, r.center().y + 0.5) * ppp;
        let px = img.get_pixel(p.x as u32, p.y as u32).0;
        egui::Color32::from_rgb(px[0], px[1], px[2])
    };
    let close = |a: egui::Color32, b: egui::Color32| {
        a.r().abs_diff(b.r()) <= 6 && a.g().abs_diff(b.g()) <= 6 && a.b().abs_diff(b.b()) <= 6
    };
    for (id, want) in [
        (ids.pick, RUNNING),
        (ids.holding, SUCCEEDED),
        (ids.place, FAILED),
        (ids.seq, IDLE),
    ] {
        let got = sample_at(id);
        assert!(close(got, want), "{id}: drew {got:?}, want {want:?}");
    }
}

#[test]
fn hovering_a_node_with_a_finding_shows_it_as_a_tooltip() {
    let (tree, ids) = sample();
    let mut f = Fixture::new(tree);
    f.findings
        .insert(ids.place, "Place needs a free surface".into());
    let mut h = harness(f);
    assert!(h.query_by_label("Place needs a free surface").is_none());
    let c = h.state().rect(ids.place).center();
    h.hover_at(c);
    h.run_steps(8);
    assert!(h.query_by_label("Place needs a free surface").is_some());
    // Nodes without findings show no tooltip.
    let c = h.state().rect(ids.pick).center();
    h.hover_at(c);
    h.run_steps(8);
    assert!(h.query_by_label("Place needs a free surface").is_none());
}

#[test]
fn the_mouse_wheel_pans_the_view() {
    let (tree, ids) = sample();
    let mut h = harness(Fixture::new(tree));
    let before = h.state().rect(ids.seq).center();
    h.hover_at(Pos2::new(40.0, 40.0));
    h.event(Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: Vec2::new(0.0, -50.0),
        phase: egui::TouchPhase::Move,
        modifiers: Modifiers::NONE,
    });
    h.run_steps(20);
    let after = h.state().rect(ids.seq).center();
    assert!(after.y < before.y - 20.0, "{before:?} -> {after:?}");
    assert!((after.x - before.x).abs() < 0.5);
}

fn harness_sized(fixture: Fixture, size: Vec2) -> Harness<'static, Fixture> {
    let mut h = Harness::builder().with_size(size).build_ui_state(
        |ui, f: &mut Fixture| {
            let states = &f.states;
            let state_of = |id: NodeId| states.get(&id).copied();
            let input = GraphInput {
                tree: &f.tree,
                states: &state_of,
                changed: &f.changed,
                breakpoints: &f.breakpoints,
                findings: &f.findings,
                names: &f.names,
            };
            let out = f.editor.show(ui, &input);
            f.actions.extend(out);
        },
        fixture,
    );
    h.run_steps(4);
    h.state_mut().actions.clear();
    h
}

fn click(h: &mut Harness<'_, Fixture>, pos: Pos2, button: PointerButton) {
    h.hover_at(pos);
    h.run_steps(1);
    press(h, pos, button, true);
    press(h, pos, button, false);
    h.run_steps(3);
}

fn shown(f: &Fixture) -> Vec<NodeId> {
    f.editor.nodes_on_screen().iter().map(|n| n.id).collect()
}

/// The left strip of a branch node, where its ▾/▸ toggle is.
fn toggle_of(f: &Fixture, id: NodeId) -> Pos2 {
    let r = f.rect(id);
    Pos2::new(r.left() + 6.0, r.center().y)
}

#[test]
fn the_toggle_collapses_a_subtree_into_one_node_and_expands_it_again() {
    let (tree, ids) = sample();
    let mut h = harness(Fixture::new(tree));
    assert_eq!(shown(h.state()).len(), 6, "a small tree opens unfolded");
    let at = toggle_of(h.state(), ids.seq);
    click(&mut h, at, PointerButton::Primary);
    let f = h.state();
    assert!(f.editor.is_collapsed(ids.seq));
    assert_eq!(shown(f), vec![ids.root, ids.seq], "the subtree is hidden");
    assert_eq!(f.editor.node_rect(ids.pick), None);
    let seq = f
        .editor
        .nodes_on_screen()
        .into_iter()
        .find(|n| n.id == ids.seq)
        .unwrap();
    assert_eq!(seq.hidden, 4, "the badge counts the folded nodes");
    assert!(
        f.actions.is_empty(),
        "the toggle does not select: {:?}",
        f.actions
    );
    save_png(&mut h, "collapsed");

    // The running node folded inside: the collapsed node shows the running colour.
    h.state_mut().states.insert(ids.place, State::Running);
    h.run_steps(2);
    assert_eq!(h.state().editor.drawn_fill(ids.seq), Some(RUNNING));
    h.state_mut().states.clear();

    // The fold survives an edit elsewhere (a re-layout) and a resize.
    let mut t = h.state().tree.clone();
    let extra = t.alloc(Node::new(NodeKind::Action(Call::new("Wave", vec![]))));
    t.attach(ids.retry, extra);
    h.state_mut().tree = t;
    h.run_steps(2);
    h.set_size(Vec2::new(800.0, 500.0));
    h.run_steps(3);
    assert!(h.state().editor.is_collapsed(ids.seq));
    assert_eq!(shown(h.state()), vec![ids.root, ids.seq]);

    // Clicking the toggle again expands it.
    let at = toggle_of(h.state(), ids.seq);
    click(&mut h, at, PointerButton::Primary);
    assert!(!h.state().editor.is_collapsed(ids.seq));
    assert_eq!(shown(h.state()).len(), 7);
}

#[test]
fn the_context_menu_collapses_expands_and_expands_all() {
    let (tree, ids) = sample();
    let mut h = harness(Fixture::new(tree));
    let open_menu = |h: &mut Harness<'_, Fixture>, id: NodeId| {
        let c = h.state().rect(id).center();
        click(h, c, PointerButton::Secondary);
    };
    open_menu(&mut h, ids.retry);
    h.get_by_label("Collapse").click();
    h.run_steps(3);
    assert!(h.state().editor.is_collapsed(ids.retry));
    assert_eq!(h.state().editor.node_rect(ids.place), None);
    open_menu(&mut h, ids.seq);
    h.get_by_label("Collapse").click();
    h.run_steps(3);
    assert_eq!(shown(h.state()), vec![ids.root, ids.seq]);

    // "Expand" opens one level; the retry stays folded.
    open_menu(&mut h, ids.seq);
    h.get_by_label("Expand").click();
    h.run_steps(3);
    assert_eq!(shown(h.state()).len(), 5);
    assert!(h.state().editor.is_collapsed(ids.retry));
    // "Expand all" on the sequence opens everything below it.
    open_menu(&mut h, ids.seq);
    h.get_by_label("Expand all").click();
    h.run_steps(3);
    assert_eq!(shown(h.state()).len(), 6);
    assert!(h.state().editor.collapsed().is_empty());
    // A leaf offers no folding.
    open_menu(&mut h, ids.pick);
    assert!(h.query_by_label("Collapse").is_none());
}

#[test]
fn ctrl_f_highlights_matches_and_enter_jumps_to_them() {
    let tree = bt_builder::format::mdsl::parse(&paper_tree(60)).unwrap();
    let pours: Vec<NodeId> = tree
        .all_preorder()
        .into_iter()
        .filter(|&n| matches!(&tree.node(n).kind, NodeKind::Action(c) if c.name == "Pour"))
        .collect();
    assert_eq!(pours.len(), 6);
    let mut h = harness_sized(Fixture::new(tree), Vec2::new(700.0, 460.0));
    // The tree was folded to fit: the Pour actions are hidden at first.
    assert!(pours
        .iter()
        .all(|&p| h.state().editor.node_rect(p).is_none()));

    h.hover_at(Pos2::new(300.0, 300.0));
    h.run_steps(1);
    h.key_press_modifiers(Modifiers::COMMAND, egui::Key::F);
    h.run_steps(3);
    assert!(
        h.state().editor.search_open(),
        "Ctrl+F opens the search bar"
    );
    h.event(Event::Text("POUR".into()));
    h.run_steps(3);
    let (matches, current) = h.state().editor.search_matches();
    assert_eq!(matches, &pours[..], "case-insensitive, in tree order");
    assert_eq!(current, None);
    assert!(h.query_by_label("0 of 6").is_some());
    save_png(&mut h, "search");

    let view = h.state().editor.view_rect().unwrap();
    let in_view = |h: &Harness<'_, Fixture>, id: NodeId| {
        h.state()
            .editor
            .node_rect(id)
            .is_some_and(|r| view.contains_rect(r))
    };
    h.key_press(egui::Key::Enter);
    h.run_steps(3);
    assert_eq!(h.state().editor.selected(), Some(pours[0]));
    assert!(h.state().actions.contains(&GraphAction::Select(pours[0])));
    assert!(in_view(&h, pours[0]), "the view pans to the match");
    assert!(h.query_by_label("1 of 6").is_some());

    for want in [pours[1], pours[2]] {
        h.key_press(egui::Key::Enter);
        h.run_steps(3);
        assert_eq!(h.state().editor.selected(), Some(want));
        assert!(in_view(&h, want));
    }
    h.key_press_modifiers(Modifiers::SHIFT, egui::Key::Enter);
    h.run_steps(3);
    assert_eq!(h.state().editor.selected(), Some(pours[1]));
    h.key_press(egui::Key::F3);
    h.run_steps(3);
    assert_eq!(h.state().editor.selected(), Some(pours[2]));
    assert!(in_view(&h, pours[2]));
    assert!(h.query_by_label("3 of 6").is_some());
    save_png(&mut h, "search-jumped");

    h.key_press(egui::Key::Escape);
    h.run_steps(3);
    assert!(!h.state().editor.search_open(), "Escape closes the bar");
    assert!(h.query_by_label("3 of 6").is_none());
    assert!(h.state().editor.search_matches().0.is_empty());

    // Ctrl+F again: the query is kept and matches again.
    h.key_press_modifiers(Modifiers::COMMAND, egui::Key::F);
    h.run_steps(3);
    assert_eq!(h.state().editor.search_matches().0, &pours[..]);
    assert!(h.query_by_label("0 of 6").is_some());
}

#[test]
fn the_minimap_shows_for_a_big_tree_and_clicking_it_pans() {
    // A tree that fits shows no minimap.
    let (tree, _) = sample();
    let h = harness(Fixture::new(tree));
    assert_eq!(h.state().editor.minimap_rect(), None);

    let tree = bt_builder::format::mdsl::parse(&paper_tree(200)).unwrap();
    let root = tree.main_root().unwrap();
    let mut h = harness_sized(Fixture::new(tree), Vec2::new(700.0, 460.0));
    h.state_mut().editor.expand_all();
    h.run_steps(3);
    let view = h.state().editor.view_rect().unwrap();
    let mini = h
        .state()
        .editor
        .minimap_rect()
        .expect("a tree bigger than the view has a minimap");
    assert!(view.contains_rect(mini));
    assert!(mini.center().x > view.center().x && mini.center().y > view.center().y);
    save_png(&mut h, "minimap");
    let before = h.state().rect(root);
    assert!(view.contains_rect(before), "the view starts at the root");

    // A click near the minimap's bottom right shows the tree's far end.
    let at = mini.right_bottom() - Vec2::new(6.0, 6.0);
    click(&mut h, at, PointerButton::Primary);
    let after = h.state().rect(root);
    assert!(
        after.center().y < before.center().y - 200.0,
        "{before:?} -> {after:?}"
    );
    assert!(!view.intersects(after), "the root went out of view");
    assert!(h.state().actions.is_empty(), "no node was selected");

    // Dragging in the minimap to its top left comes back to the root.
    let tl = mini.left_top() + Vec2::new(4.0, 4.0);
    drag(&mut h, at, tl);
    let back = h.state().rect(root);
    assert!(view.intersects(back), "{back:?} in {view:?}");
    assert!(moves(h.state()).is_empty());
}

/// The real app on a tree file, at a window size: every shown node (collapsed ones included) is
/// inside the graph's canvas with labels of at least 12 physical pixels, and no two overlap.
fn check_app_fit(tree: Option<&std::path::Path>, size: [f32; 2], nodes: usize) {
    use bt_builder::ui::{BtApp, StartOptions};
    let start = StartOptions {
        no_session: true,
        tree: tree.map(|p| p.to_path_buf()),
        ..Default::default()
    };
    let mut h = Harness::builder()
        .with_size(size)
        .build_eframe(move |cc| BtApp::new(cc, start));
    h.run_steps(6);
    let ppp = h.ctx.pixels_per_point();
    let f = GraphEditor::last_frame(&h.ctx).expect("the graph is drawn");
    let what = format!("{size:?}, {} nodes", f.total);
    assert_eq!(f.total, nodes, "{what}");
    let hidden: usize = f.nodes.iter().map(|n| n.hidden).sum();
    assert_eq!(
        f.nodes.len() + hidden,
        nodes,
        "{what}: every node is shown or counted in a badge"
    );
    assert!(f.nodes.len() >= 10, "{what}: only {} shown", f.nodes.len());
    eprintln!(
        "{what}: {} shown in a {:?} canvas",
        f.nodes.len(),
        f.view.size()
    );
    for n in &f.nodes {
        assert!(
            f.view.expand(0.5).contains_rect(n.rect),
            "{what}: {} {:?} outside {:?}",
            n.label,
            n.rect,
            f.view
        );
        assert!(
            n.label_size * ppp >= 12.0,
            "{what}: {} is {} px",
            n.label,
            n.label_size * ppp
        );
    }
    for (i, a) in f.nodes.iter().enumerate() {
        for b in &f.nodes[i + 1..] {
            assert!(
                a.rect.intersect(b.rect).area() <= 0.0 || !a.rect.intersects(b.rect),
                "{what}: {} overlaps {}",
                a.label,
                b.label
            );
        }
    }
    assert_eq!(f.minimap, None, "{what}: the tree fits, no minimap");
}

#[test]
fn a_sixty_node_paper_tree_fits_the_app_at_1600x960_and_1280x800() {
    let dir = std::env::temp_dir().join(format!("bt-ui-graph-sixty-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sixty.mdsl");
    let text = paper_tree(60);
    let parsed = bt_builder::format::mdsl::parse(&text).expect("the generated tree parses");
    assert_eq!(parsed.all_preorder().len(), 60);
    std::fs::write(&path, text).unwrap();
    for size in [[1600.0, 960.0], [1280.0, 800.0]] {
        check_app_fit(Some(&path), size, 60);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_cafe_demo_fits_the_app_at_1280x800() {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cafe/trees/clear_cups.mdsl"),
    )
    .unwrap();
    let n = bt_builder::format::mdsl::parse(&text)
        .unwrap()
        .all_preorder()
        .len();
    check_app_fit(None, [1280.0, 800.0], n);
}

/// A tree of exactly `n` nodes (n >= 3) in the paper's shapes: a root over a sequence of per-cup
/// fallbacks (a visual check, else a sequence of action calls with a nested fallback), then actions.
pub fn paper_tree(n: usize) -> String {
    let mut body = String::new();
    let mut count = 2; // root, sequence
    let mut k = 0;
    while count + 9 <= n.saturating_sub(1) {
        body.push_str(&format!(
            "        selector {{
            condition [VisualCheck, \"cup_{k} is in the trash can\"]
            sequence {{
                action [MoveTo, \"table_area\"]
                action [PickUp, \"cup_{k}\", \"table\", \"table_area\"]
                selector {{
                    condition [VisualCheck, \"cup_{k} is empty\"]
                    action [Pour, \"cup_{k}\", \"sink\", \"sink_area\"]
                }}
                action [ThrowAway, \"cup_{k}\", \"trash_can\", \"trash_area\"]
            }}
        }}
"
        ));
        count += 9;
        k += 1;
    }
    while count < n {
        body.push_str("        action [GoalCheck, \"there are no cups on the table\"]\n");
        count += 1;
    }
    format!("root {{\n    sequence {{\n{body}    }}\n}}\n")
}

#[test]
fn the_compact_layout_never_overlaps_and_keeps_parents_above_children() {
    let tree = bt_builder::format::mdsl::parse(&paper_tree(200)).unwrap();
    let size = |id: NodeId| {
        if tree.children(id).is_empty() {
            Vec2::new(150.0, 20.0)
        } else {
            Vec2::new(80.0, 20.0)
        }
    };
    for avail in [
        Vec2::new(300.0, 340.0),
        Vec2::new(620.0, 430.0),
        Vec2::new(2000.0, 400.0),
    ] {
        let a = fit_layout(&tree, &size, avail, 6.0, 1.0);
        let rects: Vec<(NodeId, Rect)> = tree
            .all_preorder()
            .iter()
            .map(|&n| (n, a.rects[&n]))
            .collect();
        assert_eq!(rects.len(), 200);
        for (i, (_, r)) in rects.iter().enumerate() {
            for (_, q) in &rects[i + 1..] {
                assert!(
                    !r.intersects(*q) || r.intersect(*q).area() <= 0.0,
                    "{avail:?}: {r:?} {q:?}"
                );
            }
        }
        for &(n, r) in &rects {
            for c in tree.children(n) {
                assert!(
                    a.rects[c].top() >= r.bottom(),
                    "{avail:?}: a child above its parent"
                );
            }
            // Stacked children come in order: down each column, columns left to right.
            if a.stacked.contains(&n) {
                for w in tree.children(n).windows(2) {
                    let (p, q) = (a.rects[&w[0]], a.rects[&w[1]]);
                    assert!(
                        q.top() >= p.bottom() || q.left() >= p.right(),
                        "{avail:?}: out of order"
                    );
                }
            }
        }
        assert_eq!(a.edges.len(), 199, "one edge per child");
    }
}

#[test]
fn folding_to_fit_keeps_the_top_and_the_users_choices() {
    let tree = bt_builder::format::mdsl::parse(&paper_tree(60)).unwrap();
    let root = tree.main_root().unwrap();
    let top = tree.children(root)[0];
    let first = tree.children(top)[0];
    let size = |id: NodeId, folded: bool| {
        let w = if tree.children(id).is_empty() {
            150.0
        } else {
            80.0
        };
        Vec2::new(if folded { w + 24.0 } else { w }, 20.0)
    };
    let avail = Vec2::new(300.0, 340.0);
    let legible = 12.0 / 14.0;
    let none = HashSet::new();
    let open: HashSet<NodeId> = [first].into_iter().collect();
    let folded = auto_collapse(&tree, &size, avail, 6.0, legible, &none, &open);
    assert!(!folded.is_empty(), "60 nodes do not fit 300x340 unfolded");
    assert!(!folded.contains(&root) && !folded.contains(&top));
    assert!(
        !folded.contains(&first),
        "a node the user opened stays open"
    );
    let shown = shown_tree(&tree, &folded);
    let sz = |id: NodeId| size(id, folded.contains(&id));
    assert!(
        best_fit_zoom(&shown, &sz, avail, 6.0) >= legible - 1e-4,
        "it fits"
    );
    // A fold the user made is kept even when everything would fit.
    let mine: HashSet<NodeId> = [first].into_iter().collect();
    let big = auto_collapse(
        &tree,
        &size,
        Vec2::new(5000.0, 5000.0),
        6.0,
        legible,
        &mine,
        &none,
    );
    assert_eq!(big, mine);
}
