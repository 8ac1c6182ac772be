//! Property tests beside the fuzzers (`fuzz/`, replayed by `fuzz_corpus`):
//!
//! - format round trips: any tree MDSL can write survives MDSL -> JSON -> MDSL, and any tree BT.CPP can
//!   express survives MDSL -> JSON -> BT.CPP XML -> JSON -> MDSL, each step giving the same tree and the same
//!   text as the first time;
//! - editing: every editor operation, applied or refused, leaves a well-shaped tree (a refused one leaves it
//!   exactly as it was), undo restores the tree before each edit exactly (ids, order, positions), redo the
//!   tree after it;
//! - the verifier never reports a path the executor cannot take: for every path finding on a generated tree,
//!   an executor whose leaves answer as the path says calls exactly the leaves of the path, in order, and
//!   then the node the finding is about.

use bt_builder::actions::ActionSet;
use bt_builder::exec::{Executor, LeafCtx, LeafStatus, Leaves, Options};
use bt_builder::format::{btcpp, json, mdsl};
use bt_builder::scene::Environment;
use bt_builder::tree::{
    Arg, Attributes, Call, Count, Editor, Family, Guard, Node, NodeId, NodeKind, Tree,
};
use bt_builder::verify::{self, call_label, Severity};
use proptest::prelude::*;
use proptest::test_runner::Config;

/// `cases` cases, or `PROPTEST_CASES` when set (for a longer run by hand).
fn config(cases: u32) -> Config {
    Config {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(cases),
        failure_persistence: None,
        ..Config::default()
    }
}

// ---------------------------------------------------------------------------------------------------------
// Generated trees

/// A tree shape, built into a [`Tree`] by [`build`].
#[derive(Debug, Clone)]
enum Gen {
    Leaf(NodeKind, Attributes),
    Inner(NodeKind, Attributes, Vec<Gen>),
}

fn name() -> impl Strategy<Value = String> {
    // A prefix no keyword, literal or BT.CPP built-in starts with.
    "[a-z0-9_]{0,6}".prop_map(|s| format!("Leaf_{s}"))
}

fn mdsl_string() -> impl Strategy<Value = String> {
    "[ -~\n\té]{0,12}".prop_filter("MDSL can write it", |s| mdsl::encode_string(s).is_some())
}

fn arg() -> impl Strategy<Value = Arg> {
    prop_oneof![
        Just(Arg::Null),
        any::<bool>().prop_map(Arg::Bool),
        (-1000i64..1000).prop_map(|n| Arg::Number(n as f64)),
        (-1.0e6f64..1.0e6).prop_map(Arg::Number),
        mdsl_string().prop_map(Arg::Str),
        "[a-z][a-z0-9_]{0,5}".prop_map(Arg::PropRef),
    ]
}

fn call() -> impl Strategy<Value = Call> {
    (name(), prop::collection::vec(arg(), 0..4)).prop_map(|(n, a)| Call::new(n, a))
}

fn attrs() -> impl Strategy<Value = Attributes> {
    let guard = || {
        (call(), any::<bool>()).prop_map(|(call, succeed_on_abort)| Guard {
            call,
            succeed_on_abort,
        })
    };
    (
        prop::option::weighted(0.1, guard()),
        prop::option::weighted(0.1, guard()),
        prop::option::weighted(0.1, call()),
        prop::option::weighted(0.1, call()),
        prop::option::weighted(0.1, call()),
    )
        .prop_map(|(while_, until, entry, exit, step)| Attributes {
            while_,
            until,
            entry,
            exit,
            step,
        })
}

fn count() -> impl Strategy<Value = Count> {
    prop_oneof![
        Just(Count::Unbounded),
        (0u64..50).prop_map(Count::Exactly),
        (0u64..20, 0u64..20).prop_map(|(a, b)| Count::Range(a.min(b), a.max(b))),
    ]
}

/// Any tree MDSL can write: every node kind, guards, callbacks and every argument type.
fn mdsl_gen() -> impl Strategy<Value = Gen> {
    let leaf = (
        prop_oneof![
            3 => call().prop_map(NodeKind::Action),
            2 => call().prop_map(NodeKind::Condition),
            1 => count().prop_map(|duration| NodeKind::Wait { duration }),
        ],
        attrs(),
    )
        .prop_map(|(k, a)| Gen::Leaf(k, a));
    leaf.prop_recursive(5, 48, 4, |inner| {
        let composite = prop_oneof![
            Just(NodeKind::Sequence),
            Just(NodeKind::Selector),
            Just(NodeKind::Parallel),
            Just(NodeKind::Race),
            Just(NodeKind::All),
        ];
        let decorator = prop_oneof![
            count().prop_map(|iterations| NodeKind::Repeat { iterations }),
            count().prop_map(|attempts| NodeKind::Retry { attempts }),
            Just(NodeKind::Flip),
            Just(NodeKind::Succeed),
            Just(NodeKind::Fail),
        ];
        prop_oneof![
            (
                composite,
                attrs(),
                prop::collection::vec(inner.clone(), 1..4)
            )
                .prop_map(|(k, a, c)| Gen::Inner(k, a, c)),
            (
                prop::collection::vec(inner.clone(), 1..4),
                any::<bool>(),
                attrs()
            )
                .prop_map(|(c, weighted, a)| {
                    let weights = weighted.then(|| (1..=c.len() as u64).collect());
                    Gen::Inner(NodeKind::Lotto { weights }, a, c)
                }),
            (decorator, attrs(), inner).prop_map(|(k, a, c)| Gen::Inner(k, a, vec![c])),
        ]
    })
}

/// A leaf BT.CPP can express: each name fixes its argument types (a port has one type), strings that are
/// not blackboard references, finite numbers, booleans, plain `$key` references; no null, no attributes.
fn btcpp_leaf() -> impl Strategy<Value = Gen> {
    let value = |k: usize| -> BoxedStrategy<Arg> {
        match k % 4 {
            0 => "[ -z|~é]{0,10}"
                .prop_filter("MDSL can write it", |s| mdsl::encode_string(s).is_some())
                .prop_map(Arg::Str)
                .boxed(),
            1 => (-1.0e6f64..1.0e6).prop_map(Arg::Number).boxed(),
            2 => any::<bool>().prop_map(Arg::Bool).boxed(),
            _ => "[a-z][a-z0-9_]{0,5}".prop_map(Arg::PropRef).boxed(),
        }
    };
    (0usize..6, any::<bool>(), 0usize..4).prop_flat_map(move |(n, condition, len)| {
        let args: Vec<BoxedStrategy<Arg>> = (0..len).map(|i| value(n + i)).collect();
        args.prop_map(move |args| {
            // Actions and conditions have distinct names: BT.CPP declares one node type per ID.
            let name = format!("{}{n}", if condition { "Is" } else { "Do" });
            let call = Call::new(name, args);
            let kind = if condition {
                NodeKind::Condition(call)
            } else {
                NodeKind::Action(call)
            };
            Gen::Leaf(kind, Attributes::default())
        })
    })
}

/// A tree BT.CPP can express: sequence, fallback, parallel-all (without loops below it), the decorators
/// with fixed counts, waits and leaves.
fn btcpp_gen(loops: bool) -> BoxedStrategy<Gen> {
    let wait = prop_oneof![
        (0u64..5000).prop_map(Count::Exactly),
        Just(Count::Unbounded)
    ]
    .prop_map(|duration| Gen::Leaf(NodeKind::Wait { duration }, Attributes::default()));
    let leaf = prop_oneof![4 => btcpp_leaf(), 1 => wait];
    leaf.prop_recursive(4, 32, 4, move |inner| {
        let fixed = prop_oneof![(0u64..20).prop_map(Count::Exactly), Just(Count::Unbounded)];
        let decorator = if loops {
            prop_oneof![
                fixed
                    .clone()
                    .prop_map(|iterations| NodeKind::Repeat { iterations }),
                fixed.prop_map(|attempts| NodeKind::Retry { attempts }),
                Just(NodeKind::Flip),
                Just(NodeKind::Succeed),
                Just(NodeKind::Fail),
            ]
            .boxed()
        } else {
            prop_oneof![
                Just(NodeKind::Flip),
                Just(NodeKind::Succeed),
                Just(NodeKind::Fail),
                Just(NodeKind::Repeat {
                    iterations: Count::Exactly(0)
                }),
            ]
            .boxed()
        };
        let composite = prop_oneof![Just(NodeKind::Sequence), Just(NodeKind::Selector)];
        let mut options = vec![
            (composite, prop::collection::vec(inner.clone(), 1..4))
                .prop_map(|(k, c)| Gen::Inner(k, Attributes::default(), c))
                .boxed(),
            (decorator, inner)
                .prop_map(|(k, c)| Gen::Inner(k, Attributes::default(), vec![c]))
                .boxed(),
        ];
        if loops {
            // Below an `all`, no counted loop: BT.CPP would make all its iterations within one tick.
            options.push(
                prop::collection::vec(btcpp_gen(false), 1..4)
                    .prop_map(|c| Gen::Inner(NodeKind::All, Attributes::default(), c))
                    .boxed(),
            );
        }
        proptest::strategy::Union::new(options)
    })
    .boxed()
}

fn build(tree: &mut Tree, g: &Gen) -> NodeId {
    let (kind, attrs, children) = match g {
        Gen::Leaf(k, a) => (k, a, &[][..]),
        Gen::Inner(k, a, c) => (k, a, &c[..]),
    };
    let mut n = Node::new(kind.clone());
    n.attrs = attrs.clone();
    let id = tree.alloc(n);
    for c in children {
        let cid = build(tree, c);
        tree.attach(id, cid);
    }
    id
}

/// The main root over `main`; with `sub`, a sequence of `main` and a branch to the root `Sub` over `sub`.
fn to_tree(main: &Gen, sub: Option<&Gen>) -> Tree {
    let mut t = Tree::new();
    let root = t.alloc(Node::new(NodeKind::Root { name: None }));
    t.add_root(root);
    let body = build(&mut t, main);
    match sub {
        Some(sub) => {
            let seq = t.alloc(Node::new(NodeKind::Sequence));
            t.attach(root, seq);
            t.attach(seq, body);
            let br = t.alloc(Node::new(NodeKind::Branch {
                reference: "Sub".into(),
            }));
            t.attach(seq, br);
            let r = t.alloc(Node::new(NodeKind::Root {
                name: Some("Sub".into()),
            }));
            t.add_root(r);
            let sb = build(&mut t, sub);
            t.attach(r, sb);
        }
        None => t.attach(root, body),
    }
    t
}

// ---------------------------------------------------------------------------------------------------------
// Format round trips

proptest! {
    #![proptest_config(config(200))]

    /// MDSL -> JSON -> MDSL: the same tree, the same text; JSON -> MDSL -> JSON: the same JSON.
    #[test]
    fn mdsl_json_mdsl_keeps_every_tree(main in mdsl_gen(), sub in prop::option::of(mdsl_gen())) {
        let tree = to_tree(&main, sub.as_ref());
        let text = mdsl::print(&tree);
        let parsed = mdsl::parse(&text).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        let exported = json::export_string(&parsed);
        let back = json::import(&exported).map_err(|e| TestCaseError::fail(format!("{e}\n{exported}")))?;
        prop_assert!(back.same_structure(&tree), "JSON changed the tree:\n{}", exported);
        prop_assert_eq!(mdsl::print(&back), text.clone());
        let again = mdsl::parse(&mdsl::print(&back)).unwrap();
        prop_assert_eq!(json::export_string(&again), exported);
    }

    /// MDSL -> JSON -> BT.CPP XML -> JSON -> MDSL for what BT.CPP can express: the same tree at every
    /// step, the same XML when exported again, the same MDSL text at the end.
    #[test]
    fn mdsl_json_xml_json_mdsl_keeps_every_expressible_tree(
        main in btcpp_gen(true),
        sub in prop::option::of(btcpp_gen(true)),
    ) {
        let tree = to_tree(&main, sub.as_ref());
        let text = mdsl::print(&tree);
        let from_mdsl = mdsl::parse(&text).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        let from_json = json::import(&json::export_string(&from_mdsl)).unwrap();
        let xml = btcpp::export(&from_json).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        let from_xml = btcpp::import(&xml).map_err(|e| TestCaseError::fail(format!("{e}\n{xml}")))?;
        prop_assert!(from_xml.same_structure(&tree), "XML changed the tree:\n{}", xml);
        prop_assert_eq!(btcpp::export(&from_xml).unwrap(), xml.clone(), "XML export is not stable");
        let json_again = json::export_string(&from_xml);
        prop_assert_eq!(&json_again, &json::export_string(&from_mdsl));
        let last = json::import(&json_again).unwrap();
        prop_assert_eq!(mdsl::print(&last), text);
    }
}

// ---------------------------------------------------------------------------------------------------------
// Editing

/// Checks the shape every editor operation promises: parent links and child lists agree, every live node
/// hangs below exactly one root (no cycles, nothing lost), roots are at the top and only there, decorators
/// have at most one child, leaves none, and the main root is still there.
fn check_shape(t: &Tree) -> Result<(), String> {
    let mut seen = vec![false; t.id_bound()];
    for &r in t.roots() {
        let n = t.get(r).ok_or("a root id is stale")?;
        if !matches!(n.kind, NodeKind::Root { .. }) || n.parent.is_some() {
            return Err(format!("root {r} is not a parentless root node"));
        }
        let mut stack = vec![r];
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut seen[id.0 as usize], true) {
                return Err(format!("{id} is reached twice"));
            }
            let n = t.get(id).ok_or(format!("{id} is stale but listed"))?;
            match n.kind.family() {
                Family::Leaf if !n.children.is_empty() => {
                    return Err(format!("leaf {id} has children"))
                }
                Family::Decorator if n.children.len() > 1 => {
                    return Err(format!("decorator {id} has {} children", n.children.len()))
                }
                _ => {}
            }
            for &c in &n.children {
                let cn = t.get(c).ok_or(format!("child {c} of {id} is stale"))?;
                if cn.parent != Some(id) {
                    return Err(format!(
                        "{c} is a child of {id} but names {:?} as parent",
                        cn.parent
                    ));
                }
                if matches!(cn.kind, NodeKind::Root { .. }) {
                    return Err(format!("root {c} is below {id}"));
                }
                stack.push(c);
            }
        }
    }
    if let Some(id) = t.ids().find(|id| !seen[id.0 as usize]) {
        return Err(format!("{id} is live but below no root"));
    }
    if t.main_root().is_none() {
        return Err("the main root is gone".into());
    }
    Ok(())
}

/// The named roots each root reaches through its branches, directly.
fn references(t: &Tree, root: NodeId) -> Vec<NodeId> {
    t.preorder(root)
        .into_iter()
        .filter_map(|id| match &t.node(id).kind {
            NodeKind::Branch { reference } => t.named_root(reference),
            _ => None,
        })
        .collect()
}

/// Whether some root reaches itself through branches.
fn has_cycle(t: &Tree) -> bool {
    t.roots().iter().any(|&r| {
        let mut stack = references(t, r);
        let mut seen = std::collections::HashSet::new();
        while let Some(x) = stack.pop() {
            if x == r {
                return true;
            }
            if seen.insert(x) {
                stack.extend(references(t, x));
            }
        }
        false
    })
}

/// Whether the formats accept the tree as it stands: every root, decorator and composite has its children,
/// every branch names a root, no root reaches itself (edits may leave a tree mid-way, as a text editor
/// may; the formats then say what is missing).
fn fully_formed(t: &Tree) -> bool {
    !has_cycle(t)
        && t.ids().all(|id| {
            let n = t.node(id);
            match &n.kind {
                NodeKind::Root { .. } => n.children.len() == 1,
                NodeKind::Branch { reference } => t.named_root(reference).is_some(),
                NodeKind::Lotto { weights: Some(w) } => {
                    w.len() == n.children.len() && !w.is_empty()
                }
                k => match k.family() {
                    Family::Composite => !n.children.is_empty(),
                    Family::Decorator => n.children.len() == 1,
                    Family::Leaf => true,
                },
            }
        })
}

#[derive(Debug, Clone)]
enum Op {
    Insert(usize, usize, NodeKind),
    Paste(usize, usize, Gen),
    Delete(usize),
    Move(usize, usize, usize),
    Wrap(usize, NodeKind),
    Unwrap(usize),
    ChangeKind(usize, NodeKind),
    EditCall(usize, Call),
    SetAttributes(usize, Attributes),
}

fn any_kind() -> impl Strategy<Value = NodeKind> {
    prop_oneof![
        call().prop_map(NodeKind::Action),
        call().prop_map(NodeKind::Condition),
        count().prop_map(|duration| NodeKind::Wait { duration }),
        Just(NodeKind::Sequence),
        Just(NodeKind::Selector),
        Just(NodeKind::Parallel),
        Just(NodeKind::All),
        Just(NodeKind::Lotto { weights: None }),
        count().prop_map(|iterations| NodeKind::Repeat { iterations }),
        count().prop_map(|attempts| NodeKind::Retry { attempts }),
        Just(NodeKind::Flip),
        Just(NodeKind::Succeed),
        Just(NodeKind::Fail),
        Just(NodeKind::Branch {
            reference: "Sub".into()
        }),
        Just(NodeKind::Root { name: None }),
        Just(NodeKind::Root {
            name: Some("Other".into())
        }),
    ]
}

fn op() -> impl Strategy<Value = Op> {
    let pick = || any::<usize>();
    prop_oneof![
        (pick(), 0usize..5, any_kind()).prop_map(|(p, i, k)| Op::Insert(p, i, k)),
        (pick(), 0usize..5, mdsl_gen()).prop_map(|(p, i, g)| Op::Paste(p, i, g)),
        pick().prop_map(Op::Delete),
        (pick(), pick(), 0usize..5).prop_map(|(a, b, i)| Op::Move(a, b, i)),
        (pick(), any_kind()).prop_map(|(a, k)| Op::Wrap(a, k)),
        pick().prop_map(Op::Unwrap),
        (pick(), any_kind()).prop_map(|(a, k)| Op::ChangeKind(a, k)),
        (pick(), call()).prop_map(|(a, c)| Op::EditCall(a, c)),
        (pick(), attrs()).prop_map(|(a, at)| Op::SetAttributes(a, at)),
    ]
}

/// Applies `op` to the editor; node picks index the tree's nodes in pre-order (a stale id now and then).
fn apply(ed: &mut Editor, op: &Op) -> bool {
    let ids = ed.tree().all_preorder();
    let at = |k: usize| {
        if k % 11 == 10 {
            NodeId(u32::MAX - 1)
        } else {
            ids[k % ids.len()]
        }
    };
    match op {
        Op::Insert(p, i, k) => ed.insert(at(*p), *i, k.clone()).is_ok(),
        Op::Paste(p, i, g) => {
            let mut src = Tree::new();
            let id = build(&mut src, g);
            ed.insert_subtree(at(*p), *i, &src, id).is_ok()
        }
        Op::Delete(a) => ed.delete(at(*a)).is_ok(),
        Op::Move(a, b, i) => ed.move_node(at(*a), at(*b), *i).is_ok(),
        Op::Wrap(a, k) => ed.wrap(at(*a), k.clone()).is_ok(),
        Op::Unwrap(a) => ed.unwrap(at(*a)).is_ok(),
        Op::ChangeKind(a, k) => ed.change_kind(at(*a), k.clone()).is_ok(),
        Op::EditCall(a, c) => ed.edit_call(at(*a), &c.name, c.args.clone()).is_ok(),
        Op::SetAttributes(a, at_) => ed.set_attributes(at(*a), at_.clone()).is_ok(),
    }
}

proptest! {
    #![proptest_config(config(150))]

    #[test]
    fn edits_keep_the_tree_well_shaped_and_undo_restores_it_exactly(
        main in mdsl_gen(),
        sub in prop::option::of(mdsl_gen()),
        ops in prop::collection::vec(op(), 1..24),
    ) {
        // Parsed from text, so nodes carry positions that undo must restore too.
        let start = mdsl::parse(&mdsl::print(&to_tree(&main, sub.as_ref()))).unwrap();
        let mut ed = Editor::new(start.clone());
        let mut applied = 0;
        for op in &ops {
            let before = ed.tree().clone();
            if apply(&mut ed, op) {
                applied += 1;
                let after = ed.tree().clone();
                check_shape(&after).map_err(|e| TestCaseError::fail(format!("{op:?}: {e}")))?;
                prop_assert!(ed.undo());
                prop_assert_eq!(ed.tree(), &before, "undo of {:?} did not restore the tree", op);
                prop_assert!(ed.redo());
                prop_assert_eq!(ed.tree(), &after, "redo of {:?} did not restore the edit", op);
                if fully_formed(&after) && mdsl::unprintable(&after).is_none() {
                    let text = mdsl::print(&after);
                    let back = mdsl::parse(&text)
                        .map_err(|e| TestCaseError::fail(format!("{op:?}: {e}\n{text}")))?;
                    prop_assert!(back.same_structure(&after));
                }
            } else {
                prop_assert_eq!(ed.tree(), &before, "refused {:?} changed the tree", op);
            }
        }
        let end = ed.tree().clone();
        for _ in 0..applied {
            prop_assert!(ed.undo());
        }
        prop_assert!(!ed.can_undo());
        prop_assert_eq!(ed.tree(), &start);
        for _ in 0..applied {
            prop_assert!(ed.redo());
        }
        prop_assert_eq!(ed.tree(), &end);
    }
}

// ---------------------------------------------------------------------------------------------------------
// The verifier's paths are the executor's

fn cafe_environment() -> Environment {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cafe/environment.json");
    Environment::from_json_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn cafe_actions() -> ActionSet {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/actions/cafe_general.json5"
    );
    ActionSet::from_json5(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A cafe leaf with arguments the scene knows (each asset at its own location), so that every error the
/// verifier finds is about a path.
fn cafe_leaf() -> impl Strategy<Value = Gen> {
    let object = prop_oneof![Just("cup_1"), Just("cup_2")];
    let place = prop_oneof![
        Just(("table", "table_area")),
        Just(("trash_can", "trash_area")),
        Just(("bucket", "bucket_area")),
    ];
    let s = |x: &str| Arg::Str(x.to_string());
    let act = (0usize..6, object, place).prop_map(move |(k, o, (a, l))| {
        let (name, args) = match k {
            0 => ("GoTo", vec![s(l)]),
            1 => ("PickUp", vec![s(o), s(a), s(l)]),
            2 => ("Place", vec![s(o), s(a), s(l)]),
            3 => ("Pour", vec![s(o), s(a), s(l)]),
            4 => ("ThrowAway", vec![s(o), s(a), s(l)]),
            _ => ("GoalCheck", vec![s("the table is clear"), s(l)]),
        };
        Gen::Leaf(
            NodeKind::Action(Call::new(name, args)),
            Attributes::default(),
        )
    });
    let check =
        prop_oneof![Just("the cup is empty"), Just("a cup is on the table")].prop_map(|q| {
            Gen::Leaf(
                NodeKind::Condition(Call::new("VisualCheck", vec![Arg::Str(q.into())])),
                Attributes::default(),
            )
        });
    prop_oneof![4 => act, 1 => check]
}

/// Trees whose runs the leaves alone decide: sequences, selectors, counted and unbounded loops, the
/// decorators, waits and branches. (Not `lotto` and `[min, max]` counts, which draw at random, nor guards,
/// parallel, race and all: the verifier treats those conservatively, as if any child could run in any order,
/// so its paths through them need not be ones this executor takes.)
fn cafe_gen() -> impl Strategy<Value = Gen> {
    let wait = Just(Gen::Leaf(
        NodeKind::Wait {
            duration: Count::Exactly(10),
        },
        Attributes::default(),
    ));
    prop_oneof![8 => cafe_leaf(), 1 => wait].prop_recursive(5, 40, 4, |inner| {
        let count = prop_oneof![(1u64..4).prop_map(Count::Exactly), Just(Count::Unbounded)];
        let decorator = prop_oneof![
            count
                .clone()
                .prop_map(|iterations| NodeKind::Repeat { iterations }),
            count.prop_map(|attempts| NodeKind::Retry { attempts }),
            Just(NodeKind::Flip),
            Just(NodeKind::Succeed),
            Just(NodeKind::Fail),
        ];
        let composite = prop_oneof![Just(NodeKind::Sequence), Just(NodeKind::Selector)];
        prop_oneof![
            (composite, prop::collection::vec(inner.clone(), 1..4)).prop_map(|(k, c)| Gen::Inner(
                k,
                Attributes::default(),
                c
            )),
            (decorator, inner).prop_map(|(k, c)| Gen::Inner(k, Attributes::default(), vec![c])),
        ]
    })
}

/// Leaves that answer as a path says: each call must be the path's next leaf, and once the path is used up
/// the next call must be the node of the finding.
struct PathLeaves<'a> {
    steps: Vec<(String, bool)>,
    next: usize,
    target: NodeId,
    tree: &'a Tree,
    /// `Some(Ok)` when the target was called right after the path, `Some(Err)` on the first mismatch.
    verdict: Option<Result<(), String>>,
}

impl PathLeaves<'_> {
    fn answer(&mut self, ctx: &LeafCtx, call: &Call) -> bool {
        if self.verdict.is_some() {
            return false;
        }
        let label = call_label(&call.name, &call.args);
        match self.steps.get(self.next) {
            Some((want, ok)) if *want == label => {
                self.next += 1;
                *ok
            }
            Some((want, _)) => {
                self.verdict = Some(Err(format!(
                    "after {} steps of the path the executor called {label} (node {}), not {want}",
                    self.next, ctx.node
                )));
                false
            }
            None => {
                self.verdict = Some(if ctx.node == self.target {
                    Ok(())
                } else {
                    Err(format!(
                        "after the whole path the executor called {label} (node {}), not the node of the finding ({})",
                        ctx.node,
                        self.tree.node(self.target).kind.label()
                    ))
                });
                false
            }
        }
    }
}

impl Leaves for PathLeaves<'_> {
    fn action(&mut self, ctx: &LeafCtx, call: &Call) -> Result<LeafStatus, String> {
        Ok(if self.answer(ctx, call) {
            LeafStatus::Succeeded
        } else {
            LeafStatus::Failed
        })
    }

    fn condition(&mut self, ctx: &LeafCtx, call: &Call) -> Result<bool, String> {
        Ok(self.answer(ctx, call))
    }

    fn delta_time(&mut self) -> f64 {
        1.0e9
    }
}

/// The leaf outcomes of a finding's path (`Label succeeded` / `Label failed`), without the loop markers.
fn leaf_steps(path: &[String]) -> Result<Vec<(String, bool)>, String> {
    path.iter()
        .filter(|s| *s != "retry" && *s != "repeat")
        .map(|s| {
            if let Some(l) = s.strip_suffix(" succeeded") {
                Ok((l.to_string(), true))
            } else if let Some(l) = s.strip_suffix(" failed") {
                Ok((l.to_string(), false))
            } else {
                Err(format!("a path step that is no leaf outcome: {s:?}"))
            }
        })
        .collect()
}

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn every_path_the_verifier_reports_is_one_the_executor_takes(
        main in cafe_gen(),
        sub in prop::option::of(cafe_gen()),
    ) {
        let tree = mdsl::parse(&mdsl::print(&to_tree(&main, sub.as_ref()))).unwrap();
        let env = cafe_environment();
        let actions = cafe_actions();
        let findings = verify::verify(&tree, &actions, &env);
        for f in findings.iter().filter(|f| f.severity == Severity::Error) {
            let target = f
                .node
                .ok_or_else(|| TestCaseError::fail(format!("a finding without a node: {f}")))?;
            let steps = leaf_steps(&f.path).map_err(TestCaseError::fail)?;
            let mut leaves = PathLeaves { steps, next: 0, target, tree: &tree, verdict: None };
            let mut ex = Executor::new(&tree, Options::seeded(1))
                .map_err(|e| TestCaseError::fail(format!("{e:?}")))?;
            for _ in 0..10_000 {
                let r = ex.step(&mut leaves);
                prop_assert!(r.error.is_none(), "step error {:?}", r.error);
                if leaves.verdict.is_some() || !ex.is_running() {
                    break;
                }
            }
            match leaves.verdict {
                Some(Ok(())) => {}
                Some(Err(e)) => {
                    return Err(TestCaseError::fail(format!("{f}\n{e}\n{}", mdsl::print(&tree))))
                }
                None => {
                    return Err(TestCaseError::fail(format!(
                        "{f}\nthe run ended after {} of {} path steps without calling the node\n{}",
                        leaves.next,
                        leaves.steps.len(),
                        mdsl::print(&tree)
                    )))
                }
            }
        }
    }
}
