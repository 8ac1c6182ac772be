//! The window of a BehaviorTree.CPP log opened for replay or a tree watched live
//! ([`crate::appcore::LogView`]): the tree in the graph editor coloured by each node's status at the
//! cursor (click a node for its history; right-click for a breakpoint when live), a time slider with step
//! buttons, the node table, the filtered transitions (click one to go there) and per-node statistics
//! (time spent RUNNING, counts per status).

use crate::appcore::{AppCore, Command, LogView};
use crate::btlog::Status;
use crate::exec::State;
use crate::tree::NodeId;
use crate::ui::graph::{GraphAction, GraphEditor, GraphInput};
use std::collections::{HashMap, HashSet};

/// A live connection's state, its errors, the nodes stopped at a breakpoint (with Release buttons) and
/// the blackboards.
#[cfg(not(target_arch = "wasm32"))]
fn live_header(ui: &mut egui::Ui, l: &crate::appcore::Live, out: &mut Vec<Command>) {
    ui.label(&l.state);
    if l.hooks_supported == Some(false) {
        ui.weak("This publisher takes no breakpoints.");
    }
    for e in l.errors.iter().rev().take(3) {
        ui.colored_label(colour(Status::Failure), e);
    }
    for &uid in &l.reached {
        ui.horizontal(|ui| {
            ui.colored_label(
                colour(Status::Running),
                format!("stopped at the breakpoint of node {uid}"),
            );
            if ui.button("Go on: SUCCESS").clicked() {
                out.push(Command::BtcppRelease { uid, success: true });
            }
            if ui.button("Go on: FAILURE").clicked() {
                out.push(Command::BtcppRelease {
                    uid,
                    success: false,
                });
            }
        });
    }
    if !l.blackboards.is_empty() {
        egui::CollapsingHeader::new(format!("Blackboards ({})", l.blackboards.len()))
            .id_salt("btlog_blackboards")
            .show(ui, |ui| {
                for (name, table) in &l.blackboards {
                    ui.strong(name);
                    egui::Grid::new(("bb", name)).striped(true).show(ui, |ui| {
                        for (k, v) in table {
                            ui.label(k);
                            ui.monospace(v.to_string());
                            ui.end_row();
                        }
                    });
                }
            });
    }
    ui.separator();
}

fn colour(s: Status) -> egui::Color32 {
    match s {
        Status::Idle => egui::Color32::GRAY,
        Status::Running => egui::Color32::from_rgb(0xe0, 0xa0, 0x20),
        Status::Success => egui::Color32::from_rgb(0x3c, 0xa0, 0x50),
        Status::Failure => egui::Color32::from_rgb(0xe5, 0x48, 0x48),
        Status::Skipped => egui::Color32::from_rgb(0x8a, 0x8a, 0xc8),
    }
}

/// What the filter fields hold while typed (applied as one command when they change).
#[derive(Default)]
pub struct LogWindow {
    node: String,
    from: String,
    to: String,
    /// The "Connect to BehaviorTree.CPP" window is open, with the address typed.
    pub connect: Option<String>,
    /// The log's tree in the graph editor (read-only).
    graph: GraphEditor,
    /// The node whose history is shown (BT.CPP uid).
    pub selected: Option<u16>,
}

/// The graph's fill for a BT.CPP status (IDLE and SKIPPED are not running).
fn state_of(s: Status) -> Option<State> {
    match s {
        Status::Running => Some(State::Running),
        Status::Success => Some(State::Succeeded),
        Status::Failure => Some(State::Failed),
        Status::Idle | Status::Skipped => None,
    }
}

impl LogWindow {
    /// The tree in the graph editor, coloured at the cursor; a click selects a node (its history shows
    /// below), a right-click's breakpoint goes to the watched process. Edits are refused: the tree is
    /// the robot's.
    fn tree_graph(
        &mut self,
        ui: &mut egui::Ui,
        v: &LogView,
        breakpoints: &HashSet<u16>,
        live: bool,
        out: &mut Vec<Command>,
    ) {
        let g = v.graph();
        let at: HashMap<u16, Status> = v.statuses().into_iter().collect();
        let states = |id: NodeId| {
            g.uid
                .get(&id)
                .and_then(|u| at.get(u))
                .and_then(|s| state_of(*s))
        };
        let bps: HashSet<NodeId> = breakpoints
            .iter()
            .filter_map(|u| g.node.get(u).copied())
            .collect();
        let (changed, findings) = (HashSet::new(), HashMap::new());
        let input = GraphInput {
            tree: &g.tree,
            states: &states,
            changed: &changed,
            breakpoints: &bps,
            findings: &findings,
            names: &[],
        };
        let actions = ui
            .allocate_ui(egui::vec2(ui.available_width(), 300.0), |ui| {
                ui.set_min_size(egui::vec2(ui.available_width(), 300.0));
                self.graph.show(ui, &input)
            })
            .inner;
        for a in actions {
            match a {
                GraphAction::Select(id) => self.selected = g.uid.get(&id).copied(),
                GraphAction::ToggleBreakpoint(id) if live => {
                    if let Some(u) = g.uid.get(&id) {
                        out.push(Command::BtcppBreakpoint(*u));
                    }
                }
                GraphAction::ToggleBreakpoint(_) => out.push(Command::SetStatus(
                    "Breakpoints are set on a live tree (File > Connect to BehaviorTree.CPP…), not on a log."
                        .into(),
                )),
                GraphAction::Edit(_) => out.push(Command::SetStatus(
                    "The BehaviorTree.CPP tree is shown as the robot runs it and cannot be edited here."
                        .into(),
                )),
            }
        }
        if let Some(uid) = self.selected {
            let Some(n) = v.log().node(uid) else {
                self.selected = None;
                return;
            };
            let hist = v.history(uid);
            ui.horizontal_wrapped(|ui| {
                ui.strong(format!("{} ({})", n.name, n.kind));
                ui.weak(format!(
                    "uid {uid} · {} · {} transitions",
                    n.path,
                    hist.len()
                ));
                if let Some(st) = v.stats().into_iter().find(|s| s.uid == uid) {
                    ui.weak(format!("· {:.3} s RUNNING", st.running));
                }
            });
            egui::ScrollArea::vertical()
                .id_salt("btlog_node_history")
                .max_height(110.0)
                .show(ui, |ui| {
                    for t in hist.iter().take(2000) {
                        let now = (t.t - v.cursor).abs() < 1e-9;
                        let text = format!("{:9.3} s  {} -> {}", t.t, t.from.name(), t.to.name());
                        let rich = egui::RichText::new(text)
                            .monospace()
                            .small()
                            .color(colour(t.to));
                        let r = ui.add(
                            egui::Label::new(if now { rich.strong() } else { rich })
                                .sense(egui::Sense::click()),
                        );
                        if r.on_hover_text("Show the tree at this time").clicked() {
                            out.push(Command::LogCursor(t.t));
                        }
                    }
                });
        }
    }
}

impl LogWindow {
    /// The "Connect to BehaviorTree.CPP" window: the address of a process running `Groot2Publisher`.
    fn connect_window(&mut self, ctx: &egui::Context, out: &mut Vec<Command>) {
        let Some(addr) = &mut self.connect else {
            return;
        };
        let mut open = true;
        let mut go = false;
        egui::Window::new("Connect to BehaviorTree.CPP")
            .open(&mut open)
            .collapsible(false)
            .show(ctx, |ui| {
                ui.label("A process running BT::Groot2Publisher (a ROS 2 robot, a test program):");
                ui.horizontal(|ui| {
                    ui.label("Host:port");
                    let r = ui.text_edit_singleline(addr);
                    if r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                        go = true;
                    }
                });
                #[cfg(target_arch = "wasm32")]
                ui.weak("The browser build cannot open ZeroMQ connections: use the desktop app.");
                if ui.button("Connect").clicked() {
                    go = true;
                }
            });
        if go {
            out.push(Command::ConnectBtcpp(addr.trim().to_string()));
            self.connect = None;
        } else if !open {
            self.connect = None;
        }
    }

    /// Draws the window when a log is open; what the user does goes into `out`.
    pub fn show(&mut self, ctx: &egui::Context, core: &AppCore, out: &mut Vec<Command>) {
        self.connect_window(ctx, out);
        #[cfg(not(target_arch = "wasm32"))]
        if core.log_view().is_none() {
            if let Some(l) = core.live() {
                let mut open = true;
                egui::Window::new(format!("BehaviorTree.CPP at {}", l.address))
                    .id(egui::Id::new("btlog_window"))
                    .open(&mut open)
                    .show(ctx, |ui| {
                        ui.label(&l.state);
                        for e in &l.errors {
                            ui.colored_label(colour(Status::Failure), e);
                        }
                    });
                if !open {
                    out.push(Command::CloseLog);
                }
            }
        }
        let Some(v) = core.log_view() else {
            return;
        };
        let log = v.log();
        let mut open = true;
        egui::Window::new(format!("BehaviorTree.CPP log: {}", v.name))
            .id(egui::Id::new("btlog_window"))
            .open(&mut open)
            .default_size([720.0, 760.0])
            .show(ctx, |ui| {
                #[cfg(not(target_arch = "wasm32"))]
                if let Some(l) = core.live() {
                    live_header(ui, l, out);
                }
                if v.sessions.len() > 1 {
                    ui.horizontal(|ui| {
                        ui.label("Session");
                        for i in 0..v.sessions.len() {
                            if ui.selectable_label(v.session == i, format!("{}", i + 1)).clicked() {
                                out.push(Command::LogSession(i));
                            }
                        }
                    });
                }
                if let Some(t) = &log.truncated {
                    ui.colored_label(
                        colour(Status::Failure),
                        format!(
                            "The last record is cut at byte {} ({} of {} bytes): the whole records before it are shown.",
                            t.offset, t.bytes, t.record_len
                        ),
                    );
                }
                let end = log.end();
                ui.horizontal(|ui| {
                    if ui.button("◀").on_hover_text("Previous transition").clicked() {
                        out.push(Command::LogStep(false));
                    }
                    if ui.button("▶").on_hover_text("Next transition").clicked() {
                        out.push(Command::LogStep(true));
                    }
                    let mut t = v.cursor;
                    ui.spacing_mut().slider_width = (ui.available_width() - 90.0).max(80.0);
                    if ui
                        .add(egui::Slider::new(&mut t, 0.0..=end.max(1e-6)).suffix(" s"))
                        .changed()
                    {
                        out.push(Command::LogCursor(t));
                    }
                });
                ui.horizontal(|ui| {
                    ui.label("Node");
                    let a = ui.add(egui::TextEdit::singleline(&mut self.node).desired_width(140.0).hint_text("path contains"));
                    ui.label("from");
                    let b = ui.add(egui::TextEdit::singleline(&mut self.from).desired_width(50.0).hint_text("s"));
                    ui.label("to");
                    let c = ui.add(egui::TextEdit::singleline(&mut self.to).desired_width(50.0).hint_text("s"));
                    if a.changed() || b.changed() || c.changed() {
                        out.push(Command::LogFilter {
                            node: self.node.clone(),
                            from: self.from.trim().parse().ok(),
                            to: self.to.trim().parse().ok(),
                        });
                    }
                });
                ui.separator();
                #[cfg(not(target_arch = "wasm32"))]
                let (bps, live): (HashSet<u16>, bool) = core
                    .live()
                    .map(|l| (l.breakpoints.iter().copied().collect(), l.hooks_supported != Some(false)))
                    .unwrap_or_default();
                #[cfg(target_arch = "wasm32")]
                let (bps, live): (HashSet<u16>, bool) = (HashSet::new(), false);
                self.tree_graph(ui, v, &bps, live, out);
                ui.separator();
                let statuses = v.statuses();
                ui.columns(2, |cols| {
                    cols[0].strong(format!("Nodes at {:.3} s", v.cursor));
                    egui::ScrollArea::vertical().id_salt("btlog_nodes").max_height(300.0).show(&mut cols[0], |ui| {
                        for n in &log.nodes {
                            let depth = {
                                let mut d = 0;
                                let mut p = n.parent;
                                while let Some(u) = p {
                                    d += 1;
                                    p = log.node(u).and_then(|x| x.parent);
                                    if d > 64 {
                                        break;
                                    }
                                }
                                d
                            };
                            let s = statuses.iter().find(|(u, _)| *u == n.uid).map(|x| x.1).unwrap_or(Status::Idle);
                            ui.horizontal(|ui| {
                                ui.add_space(depth as f32 * 10.0);
                                #[cfg(not(target_arch = "wasm32"))]
                                if let Some(l) = core.live().filter(|l| l.hooks_supported != Some(false)) {
                                    let on = l.breakpoints.contains(&n.uid);
                                    if ui
                                        .selectable_label(on, "⏸")
                                        .on_hover_text("Breakpoint: the robot's tree stops before this node (Groot2's hooks)")
                                        .clicked()
                                    {
                                        out.push(Command::BtcppBreakpoint(n.uid));
                                    }
                                }
                                // A dot in the status's colour (painted: the default fonts lack a bullet).
                                let (r, painter) = ui.allocate_painter(egui::vec2(10.0, 10.0), egui::Sense::hover());
                                painter.circle_filled(r.rect.center(), 4.0, colour(s));
                                ui.label(format!("{} ({})", n.name, n.kind)).on_hover_text(format!("uid {} · {} · {}", n.uid, n.path, s.name()));
                            });
                        }
                    });
                    cols[1].strong("Transitions");
                    egui::ScrollArea::vertical().id_salt("btlog_transitions").max_height(300.0).show(&mut cols[1], |ui| {
                        for t in v.filtered().take(2000) {
                            let text = format!("{:9.3}  {}  {} -> {}", t.t, t.path, t.from.name(), t.to.name());
                            let r = ui.add(
                                egui::Label::new(egui::RichText::new(text).monospace().small().color(colour(t.to)))
                                    .sense(egui::Sense::click()),
                            );
                            if r.clicked() {
                                out.push(Command::LogCursor(t.t));
                            }
                        }
                    });
                });
                ui.separator();
                egui::CollapsingHeader::new("Statistics: time RUNNING and transitions per status")
                    .id_salt("btlog_stats")
                    .show(ui, |ui| {
                        egui::ScrollArea::vertical().id_salt("btlog_stats_list").max_height(200.0).show(ui, |ui| {
                            egui::Grid::new("btlog_stats_grid").striped(true).show(ui, |ui| {
                                ui.strong("node");
                                ui.strong("running s");
                                for s in Status::ALL {
                                    ui.strong(s.name());
                                }
                                ui.end_row();
                                for st in v.stats() {
                                    ui.label(&st.path);
                                    ui.label(format!("{:.3}", st.running));
                                    for s in Status::ALL {
                                        ui.label(st.count(s).to_string());
                                    }
                                    ui.end_row();
                                }
                            });
                        });
                    });
            });
        if !open {
            out.push(Command::CloseLog);
        }
    }
}
