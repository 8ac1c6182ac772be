//! The verifier's checks: per-node checks against the definitions and the scene, and precondition checks
//! over the states the flow analysis found reaching each leaf.

use super::flow::binder;
use super::state::{eval, judge, Hand, Loc, States, Sym, Tri, Verdict};
use super::{call_label, finding_at, Finding, Severity, CURRENT_LOCATION};
use crate::actions::{ActionSet, ArgRole, DefKind, Formula, Predicate, Term};
use crate::scene::Environment;
use crate::tree::{Arg, Call, NodeId, NodeKind, Tree};

fn list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.to_lowercase().chars().collect();
    let b: Vec<char> = b.to_lowercase().chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for i in 1..=a.len() {
        let mut cur = vec![i; b.len() + 1];
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            cur[j] = (prev[j] + 1).min(cur[j - 1] + 1).min(prev[j - 1] + cost);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// Checks every node of every root (reachable or not) on its own.
pub(crate) fn nodes(tree: &Tree, actions: &ActionSet, env: &Environment) -> Vec<Finding> {
    let mut out = Vec::new();
    for id in tree.all_preorder() {
        let node = tree.node(id);
        match &node.kind {
            NodeKind::Action(call) | NodeKind::Condition(call) => {
                let as_condition = matches!(node.kind, NodeKind::Condition(_));
                leaf(tree, id, call, as_condition, actions, env, &mut out);
            }
            NodeKind::Branch { reference } if tree.named_root(reference).is_none() => {
                out.push(finding_at(
                    tree,
                    id,
                    Severity::Error,
                    format!("branch [{reference}]: there is no root named '{reference}'"),
                    Vec::new(),
                ));
            }
            NodeKind::Parallel | NodeKind::Race | NodeKind::All => {
                let busy: Vec<&str> = node
                    .children
                    .iter()
                    .filter_map(|&c| first_effectful_action(tree, actions, c))
                    .collect();
                if busy.len() >= 2 {
                    out.push(finding_at(
                        tree,
                        id,
                        Severity::Warning,
                        format!(
                            "{} runs robot actions in {} branches at the same time ({}); one robot does one \
                             thing at a time, and the verifier checks their preconditions in every interleaving",
                            node.kind.keyword(),
                            busy.len(),
                            busy.join(", ")
                        ),
                        Vec::new(),
                    ));
                }
            }
            _ => {}
        }
        let attrs = &node.attrs;
        for g in [&attrs.while_, &attrs.until].into_iter().flatten() {
            if let Some(def) = actions.get(&g.call.name) {
                if def.args.len() != g.call.args.len() {
                    out.push(finding_at(
                        tree,
                        id,
                        Severity::Error,
                        format!(
                            "guard {}: {} takes {} argument{} ({}) but {} {} given",
                            call_label(&g.call.name, &g.call.args),
                            def.name,
                            def.args.len(),
                            plural(def.args.len()),
                            def.signature(),
                            g.call.args.len(),
                            if g.call.args.len() == 1 {
                                "was"
                            } else {
                                "were"
                            }
                        ),
                        Vec::new(),
                    ));
                }
            }
        }
    }
    out
}

fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

fn first_effectful_action<'a>(tree: &'a Tree, actions: &ActionSet, id: NodeId) -> Option<&'a str> {
    tree.preorder(id)
        .into_iter()
        .find_map(|n| match &tree.node(n).kind {
            NodeKind::Action(c) if actions.get(&c.name).is_some_and(|d| !d.effects.is_empty()) => {
                Some(c.name.as_str())
            }
            _ => None,
        })
}

fn leaf(
    tree: &Tree,
    id: NodeId,
    call: &Call,
    as_condition: bool,
    actions: &ActionSet,
    env: &Environment,
    out: &mut Vec<Finding>,
) {
    let label = call_label(&call.name, &call.args);
    let mut err = |sev: Severity, msg: String| {
        out.push(finding_at(
            tree,
            id,
            sev,
            format!("{label}: {msg}"),
            Vec::new(),
        ));
    };
    let Some(def) = actions.get(&call.name) else {
        let close = actions
            .names()
            .into_iter()
            .filter(|n| edit_distance(n, &call.name) <= 2)
            .min_by_key(|n| edit_distance(n, &call.name));
        let hint = match close {
            Some(n) => format!("; did you mean '{n}'?"),
            None => format!(" (defined: {})", list(&actions.names())),
        };
        err(
            Severity::Error,
            format!(
                "unknown {} '{}': it is not in the action definitions{hint}",
                if as_condition { "condition" } else { "action" },
                call.name
            ),
        );
        return;
    };
    if as_condition && def.kind == DefKind::Action {
        err(
            Severity::Error,
            format!(
                "{} is defined as an action; call it with action [{}, ...], not condition",
                def.name, def.name
            ),
        );
    } else if as_condition && !def.effects.is_empty() {
        let effects: Vec<String> = def.effects.iter().map(|e| e.to_string()).collect();
        err(
            Severity::Error,
            format!(
                "{} changes the world ({}), so it takes time: call it with action [{}, ...], not condition",
                def.name,
                effects.join(", "),
                def.name
            ),
        );
    }
    if call.args.len() != def.args.len() {
        err(
            Severity::Error,
            format!(
                "{} takes {} argument{} ({}) but {} {} given",
                def.name,
                def.args.len(),
                plural(def.args.len()),
                def.signature(),
                call.args.len(),
                if call.args.len() == 1 { "was" } else { "were" }
            ),
        );
    }
    for (a, d) in call.args.iter().zip(&def.args) {
        let name = match a {
            Arg::Str(s) => s.as_str(),
            Arg::PropRef(_) => continue,
            other => {
                if d.role != ArgRole::Text {
                    err(
                        Severity::Error,
                        format!("@{} must name {}, not {other}", d.name, role_noun(d.role)),
                    );
                }
                continue;
            }
        };
        match d.role {
            ArgRole::Text => {
                if name.trim().is_empty() {
                    err(Severity::Warning, format!("@{} is empty", d.name));
                }
            }
            ArgRole::Object => {
                let have = env.objects_metadata.is_some() || !env.instance_names().is_empty();
                if have && !env.is_object(name) {
                    let mut known = env.object_names();
                    known.extend(env.instance_names());
                    err(
                        Severity::Error,
                        format!(
                            "'{name}' is not an object of the scene (objects: {})",
                            list(&known)
                        ),
                    );
                }
            }
            ArgRole::Asset => {
                if env.assets_metadata.is_some() && !env.is_asset(name) {
                    err(
                        Severity::Error,
                        format!(
                            "'{name}' is not an asset of the scene (assets: {})",
                            list(&env.asset_names())
                        ),
                    );
                }
            }
            ArgRole::Location => {
                if name != CURRENT_LOCATION
                    && env.semantic_map_locations.is_some()
                    && !env.is_location(name)
                {
                    err(
                        Severity::Error,
                        format!(
                            "'{name}' is not a location of the scene (locations: {})",
                            list(&env.location_names())
                        ),
                    );
                }
            }
        }
    }
    // An asset used at a location the scene does not relate it to.
    let text_of = |role: ArgRole| {
        def.args
            .iter()
            .position(|d| d.role == role)
            .and_then(|i| call.args.get(i))
            .and_then(Arg::as_text)
    };
    if let (Some(asset), Some(loc)) = (text_of(ArgRole::Asset), text_of(ArgRole::Location)) {
        if loc != CURRENT_LOCATION
            && env.location_asset_relations.is_some()
            && env.is_asset(asset)
            && env.is_location(loc)
            && !env.assets_at(loc).contains(&asset)
        {
            let at = env.locations_of_asset(asset);
            let hint = if at.is_empty() {
                format!("no location lists '{asset}'")
            } else {
                format!("'{asset}' is at {}", list(&at))
            };
            err(
                Severity::Error,
                format!(
                    "'{asset}' is not at '{loc}' (location_asset_relations: '{loc}' has {}; {hint})",
                    list(&env.assets_at(loc))
                ),
            );
        }
    }
}

fn role_noun(r: ArgRole) -> &'static str {
    match r {
        ArgRole::Object => "an object",
        ArgRole::Asset => "an asset",
        ArgRole::Location => "a location",
        ArgRole::Text => "a text",
    }
}

/// Checks every leaf's preconditions in every state that reaches it.
///
/// A precondition false in some state (whatever any failed action did), or unknown for a reason other than
/// a failed action, is an error with the shortest path to such a state. One that is false only in some of
/// the possibilities a failed action left is a warning naming that action; it is reported only when no
/// state makes it an error.
pub(crate) fn preconditions(
    tree: &Tree,
    actions: &ActionSet,
    env: &Environment,
    incoming: &std::collections::HashMap<NodeId, States>,
) -> Vec<Finding> {
    let mut out = Vec::new();
    let mut ids: Vec<&NodeId> = incoming.keys().collect();
    ids.sort();
    for &id in ids {
        let states = &incoming[&id];
        let Some(call) = tree.node(id).kind.call() else {
            continue;
        };
        let Some(def) = actions.get(&call.name) else {
            continue;
        };
        let bind = binder(def, &call.args);
        let label = call_label(&call.name, &call.args);
        for f in &def.preconditions {
            // The error witness (state, path) and the warning witness (scenarios, path), shortest path each.
            let mut error: Option<(Sym, &Vec<String>)> = None;
            let mut warning: Option<(Vec<String>, &Vec<String>)> = None;
            let mut definite = true;
            for (s, p) in states.iter() {
                let j = judge(env, f, s, &bind);
                if j.verdict != Verdict::Fails || j.doubted {
                    definite = false;
                }
                match j.verdict {
                    Verdict::Holds => {}
                    Verdict::Fails | Verdict::Unknown => {
                        if error.as_ref().is_none_or(|(_, q)| p.len() < q.len()) {
                            error = Some((j.witness.unwrap_or_else(|| s.clone()), p));
                        }
                    }
                    Verdict::Doubt(why) => {
                        if warning.as_ref().is_none_or(|(_, q)| p.len() < q.len()) {
                            warning = Some((why, p));
                        }
                    }
                }
            }
            if let Some((witness, path)) = error {
                let msg = describe(env, f, &witness, definite, &bind);
                out.push(finding_at(
                    tree,
                    id,
                    Severity::Error,
                    format!("{label}: {msg}"),
                    path.clone(),
                ));
            } else if let Some((why, path)) = warning {
                let text = f.render(&|t| bind(t).unwrap_or_else(|| t.to_string()));
                out.push(finding_at(
                    tree,
                    id,
                    Severity::Warning,
                    format!("{label}: {text} holds unless {}", why.join(", or ")),
                    path.clone(),
                ));
            }
        }
    }
    out
}

/// Says why a precondition fails in state `s` (its parts known), in the user's terms.
fn describe(
    env: &Environment,
    f: &Formula,
    s: &Sym,
    definite: bool,
    bind: &dyn Fn(&Term) -> Option<String>,
) -> String {
    let is = if definite { "is" } else { "may be" };
    let not = if definite { "is not" } else { "may not be" };
    let holds = |h: &str| {
        if definite {
            format!("it holds '{h}'")
        } else {
            format!("it may hold '{h}'")
        }
    };
    match f {
        Formula::Or(xs) | Formula::And(xs) => {
            match xs.iter().find(|x| eval(env, x, s, bind) != Tri::True) {
                Some(first) => describe(env, first, s, definite, bind),
                None => generic(f, definite, bind),
            }
        }
        Formula::Atom(a) => {
            let arg = |i: usize| a.args.get(i).and_then(bind).unwrap_or_default();
            match a.predicate {
                Predicate::Holding => {
                    let o = arg(0);
                    match s.hand() {
                        Hand::Empty => format!("'{o}' {not} in hand (the hand {is} empty)"),
                        Hand::Holding(h) => format!("'{o}' {not} in hand ({})", holds(&h)),
                        Hand::Unknown => {
                            format!("'{o}' may not be in hand (what the hand holds is unknown)")
                        }
                    }
                }
                Predicate::HandEmpty => match s.hand() {
                    Hand::Holding(h) => format!("the hand {is} full ({})", holds(&h)),
                    _ => "the hand may be full (what it holds is unknown)".to_string(),
                },
                Predicate::RobotAt => {
                    let l = arg(0);
                    match s.loc() {
                        Loc::At(x) if definite => {
                            format!("the robot is not at '{l}' (it is at '{x}')")
                        }
                        Loc::At(x) => format!("the robot may not be at '{l}' (it may be at '{x}')"),
                        Loc::Between => format!(
                            "the robot may not be at '{l}' (it may have stopped on its way somewhere)"
                        ),
                        Loc::Unknown => format!(
                            "the robot may not be at '{l}' (where it is is unknown; go there first)"
                        ),
                    }
                }
                Predicate::AssetOpen => format!("'{}' {not} open", arg(0)),
                Predicate::AssetClosed => format!("'{}' {not} closed", arg(0)),
                _ => generic(f, definite, bind),
            }
        }
        Formula::Not(_) => generic(f, definite, bind),
    }
}

fn generic(f: &Formula, definite: bool, bind: &dyn Fn(&Term) -> Option<String>) -> String {
    let text = f.render(&|t| bind(t).unwrap_or_else(|| t.to_string()));
    if definite {
        format!("precondition '{text}' does not hold")
    } else {
        format!("precondition '{text}' may not hold")
    }
}
