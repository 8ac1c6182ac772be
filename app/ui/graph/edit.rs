//! What the editor offers: where a dragged node may drop, and the context menu's entries.

use super::layout::{H_GAP, V_GAP};
use super::GraphAction;
use crate::appcore::TreeEdit;
use crate::tree::{Call, Count, Family, NodeId, NodeKind, Tree};
use egui::{Pos2, Rect};
use std::collections::HashMap;

/// Whether `parent` can take one more child without breaking the shape rules (composites always;
/// decorators and roots only while empty).
pub fn can_take_child(tree: &Tree, parent: NodeId) -> bool {
    match tree.get(parent) {
        Some(n) => match n.kind.family() {
            Family::Composite => true,
            Family::Decorator => n.children.is_empty(),
            Family::Leaf => false,
        },
        None => false,
    }
}

/// Where `dragged` goes when dropped at `pos` (canvas coordinates), as `(parent, index)` with the index
/// counted the way [`crate::tree::Editor::move_node`] expects; `None` when the drop means nothing (or
/// would leave the node where it is) and the node snaps back.
///
/// Dropping onto a composite, or an empty decorator or root, makes the node its last child. Dropping onto
/// another node puts it left or right of that node among its siblings, by which half was hit. Dropping into
/// the row of a composite's children, between or beside them, inserts it there.
pub fn drop_target(
    tree: &Tree,
    rects: &HashMap<NodeId, Rect>,
    dragged: NodeId,
    pos: Pos2,
) -> Option<(NodeId, usize)> {
    let node = tree.get(dragged)?;
    if matches!(node.kind, NodeKind::Root { .. }) {
        return None;
    }
    let outside = |n: NodeId| !tree.is_ancestor_or_self(dragged, n);

    let hit = tree
        .all_preorder()
        .into_iter()
        .filter(|&n| outside(n))
        .find(|n| rects.get(n).is_some_and(|r| r.contains(pos)));

    let target = match hit {
        Some(t) if can_take_child(tree, t) => Some((t, tree.children(t).len())),
        Some(t) => {
            let parent = tree.parent(t)?;
            if tree.node(parent).kind.family() != Family::Composite {
                return None;
            }
            let i = tree.children(parent).iter().position(|&c| c == t)?;
            // Children side by side: before or after by the half hit; stacked in a column: by height.
            let kids = tree.children(parent);
            let column = kids.len() > 1
                && matches!((rects.get(&kids[0]), rects.get(&kids[1])), (Some(a), Some(b)) if b.top() >= a.bottom());
            let r = rects[&t];
            let right = if column {
                pos.y > r.center().y
            } else {
                pos.x > r.center().x
            };
            Some((parent, i + usize::from(right)))
        }
        None => gap_target(tree, rects, pos, &outside),
    };
    let (parent, index) = target?;
    if node.parent != Some(parent) {
        return can_take_child(tree, parent).then_some((parent, index));
    }
    // Same parent: dropping just before or after itself changes nothing.
    let cur = tree.children(parent).iter().position(|&c| c == dragged)?;
    (index != cur && index != cur + 1).then_some((parent, index))
}

/// The composite whose row of children `pos` falls into (near horizontally), and the index there.
fn gap_target(
    tree: &Tree,
    rects: &HashMap<NodeId, Rect>,
    pos: Pos2,
    outside: &dyn Fn(NodeId) -> bool,
) -> Option<(NodeId, usize)> {
    let mut best: Option<(f32, NodeId)> = None;
    for p in tree.all_preorder() {
        if !outside(p) || tree.node(p).kind.family() != Family::Composite {
            continue;
        }
        let kids: Vec<Rect> = tree
            .children(p)
            .iter()
            .filter_map(|c| rects.get(c).copied())
            .collect();
        let Some(span) = kids.iter().copied().reduce(|a, b| a.union(b)) else {
            continue;
        };
        if pos.y < span.top() - V_GAP / 4.0 || pos.y > span.bottom() + V_GAP / 4.0 {
            continue;
        }
        let dx = if pos.x < span.left() {
            span.left() - pos.x
        } else if pos.x > span.right() {
            pos.x - span.right()
        } else {
            0.0
        };
        if dx <= 3.0 * H_GAP && best.is_none_or(|(d, _)| dx < d) {
            best = Some((dx, p));
        }
    }
    let (_, p) = best?;
    let index = tree
        .children(p)
        .iter()
        .filter(|c| rects.get(c).is_some_and(|r| r.center().x < pos.x))
        .count();
    Some((p, index))
}

fn action(name: &str) -> NodeKind {
    NodeKind::Action(Call::new(name, Vec::new()))
}

fn condition(name: &str) -> NodeKind {
    NodeKind::Condition(Call::new(name, Vec::new()))
}

/// The decorators and composites offered by "Wrap in".
pub fn wrap_kinds() -> Vec<NodeKind> {
    vec![
        NodeKind::Retry {
            attempts: Count::Exactly(3),
        },
        NodeKind::Repeat {
            iterations: Count::Exactly(2),
        },
        NodeKind::Flip,
        NodeKind::Succeed,
        NodeKind::Fail,
        NodeKind::Sequence,
        NodeKind::Selector,
    ]
}

/// The kinds offered by "Change kind" for a node of kind `kind` (its own kind left out).
pub fn change_kinds(kind: &NodeKind) -> Vec<NodeKind> {
    let count = match kind {
        NodeKind::Retry { attempts: c } | NodeKind::Repeat { iterations: c } => Some(*c),
        _ => None,
    };
    let all = match kind {
        NodeKind::Root { .. } => Vec::new(),
        k if k.family() == Family::Composite => vec![
            NodeKind::Sequence,
            NodeKind::Selector,
            NodeKind::Parallel,
            NodeKind::Race,
            NodeKind::All,
        ],
        k if k.family() == Family::Decorator => vec![
            NodeKind::Flip,
            NodeKind::Succeed,
            NodeKind::Fail,
            NodeKind::Retry {
                attempts: count.unwrap_or(Count::Exactly(3)),
            },
            NodeKind::Repeat {
                iterations: count.unwrap_or(Count::Exactly(2)),
            },
        ],
        NodeKind::Action(c) => vec![NodeKind::Condition(c.clone())],
        NodeKind::Condition(c) => vec![NodeKind::Action(c.clone())],
        _ => Vec::new(),
    };
    all.into_iter()
        .filter(|k| k.keyword() != kind.keyword())
        .collect()
}

/// The context menu of node `id`; pushes what the user chose into `out`. Menu items close the menu.
pub fn node_menu(
    ui: &mut egui::Ui,
    tree: &Tree,
    id: NodeId,
    names: &[String],
    breakpoint: bool,
    out: &mut Vec<GraphAction>,
) {
    let Some(node) = tree.get(id) else {
        ui.close();
        return;
    };
    let is_root = matches!(node.kind, NodeKind::Root { .. });
    ui.label(egui::RichText::new(node.kind.label()).strong());
    ui.separator();

    if can_take_child(tree, id) {
        let index = node.children.len();
        let mut insert = |ui: &mut egui::Ui, label: &str, kind: NodeKind| {
            if ui.button(label).clicked() {
                out.push(GraphAction::Edit(TreeEdit::Insert {
                    parent: id,
                    index,
                    kind,
                }));
                ui.close();
            }
        };
        ui.menu_button("Add action", |ui| {
            if names.is_empty() {
                ui.weak("no actions defined");
            }
            for n in names {
                insert(ui, n, action(n));
            }
        });
        ui.menu_button("Add condition", |ui| {
            if names.is_empty() {
                ui.weak("no conditions defined");
            }
            for n in names {
                insert(ui, n, condition(n));
            }
        });
        ui.menu_button("Add composite", |ui| {
            for k in [NodeKind::Sequence, NodeKind::Selector, NodeKind::Parallel] {
                insert(ui, k.keyword(), k);
            }
        });
    }

    if !is_root {
        ui.menu_button("Wrap in", |ui| {
            for k in wrap_kinds() {
                if ui.button(k.label()).clicked() {
                    out.push(GraphAction::Edit(TreeEdit::Wrap { node: id, kind: k }));
                    ui.close();
                }
            }
        });
        if node.children.len() == 1 && ui.button("Unwrap").clicked() {
            out.push(GraphAction::Edit(TreeEdit::Unwrap(id)));
            ui.close();
        }
        let kinds = change_kinds(&node.kind);
        if !kinds.is_empty() {
            ui.menu_button("Change kind", |ui| {
                for k in kinds {
                    if ui.button(k.label()).clicked() {
                        out.push(GraphAction::Edit(TreeEdit::ChangeKind {
                            node: id,
                            kind: k,
                        }));
                        ui.close();
                    }
                }
            });
        }
    }

    ui.separator();
    let bp = if breakpoint {
        "Remove breakpoint"
    } else {
        "Set breakpoint"
    };
    if ui.button(bp).clicked() {
        out.push(GraphAction::ToggleBreakpoint(id));
        ui.close();
    }
    if !matches!(node.kind, NodeKind::Root { name: None }) && ui.button("Delete").clicked() {
        out.push(GraphAction::Edit(TreeEdit::Delete(id)));
        ui.close();
    }
}
