//! MDSL parser and printer: positions, errors, canonical layout and generated round trips.

use bt_builder::format::mdsl::{
    encode_string, parse, print, unprintable, ATTRIBUTE_KEYWORDS, NODE_KEYWORDS,
};
use bt_builder::tree::{Arg, Attributes, Call, Count, Guard, Node, NodeId, NodeKind, Tree};
use proptest::prelude::*;

#[test]
fn parses_every_node_kind_and_prints_canonically() {
    let text = r#"/* the main tree */
ROOT {
  Selector while(IsAwake) then succeed entry(Start, 1) {
    lotto [1, 2] { action [A, "x", 2.5, true, null, $prop] condition [C] }
    repeat [2, 4] { flip { succeed { fail { wait [10, 20] } } } }
    retry [3] { parallel { race { all { wait [5] wait } } } }
    sequence until(Done) step(Tick) exit(Leave, "bye") { branch [Sub] }
  }
}
root [Sub] { action [Leaf] }
"#;
    let tree = parse(text).expect("valid definition");
    let printed = print(&tree);
    let expected = r#"root {
    selector while(IsAwake) then succeed entry(Start, 1) {
        lotto [1, 2] {
            action [A, "x", 2.5, true, null, $prop]
            condition [C]
        }
        repeat [2, 4] {
            flip {
                succeed {
                    fail {
                        wait [10, 20]
                    }
                }
            }
        }
        retry [3] {
            parallel {
                race {
                    all {
                        wait [5]
                        wait
                    }
                }
            }
        }
        sequence until(Done) step(Tick) exit(Leave, "bye") {
            branch [Sub]
        }
    }
}

root [Sub] {
    action [Leaf]
}
"#;
    assert_eq!(printed, expected);
    let again = parse(&printed).expect("canonical text parses");
    assert!(again.same_structure(&tree));
    assert_eq!(print(&again), printed, "canonical text is a fixed point");
}

#[test]
fn nodes_carry_line_and_column() {
    let text = "root {\n    sequence {\n        action [PickUp, \"cup\"]\n    }\n}\n";
    let tree = parse(text).unwrap();
    let action = tree
        .ids()
        .find(|&id| matches!(tree.node(id).kind, NodeKind::Action(_)))
        .unwrap();
    let span = tree.node(action).span.unwrap();
    assert_eq!((span.line, span.col), (3, 9));
    assert_eq!(&text[span.start..span.end], "action [PickUp, \"cup\"]");
    let seq = tree.parent(action).unwrap();
    let s = tree.node(seq).span.unwrap();
    assert_eq!((s.line, s.col), (2, 5));
    assert!(text[s.start..s.end].ends_with('}'));
}

fn err(text: &str) -> (u32, u32, String) {
    let e = parse(text).expect_err("must be rejected");
    (e.line, e.col, e.message)
}

#[test]
fn errors_have_line_column_and_mistreevous_meaning() {
    let (l, c, m) = err("root {\n  sequence {\n    action [a]\n    action [b, c]\n  }\n}");
    assert_eq!((l, c), (4, 16));
    assert!(m.contains("invalid action node argument value 'c'"), "{m}");

    let (l, c, m) = err("root {\n  flip {\n    action [a]\n    action [b]\n  }\n}");
    assert_eq!((l, c), (4, 5));
    assert!(
        m.contains("a decorator node must only have a single child node"),
        "{m}"
    );

    let (l, c, m) = err("root {\n  sequence {\n  }\n}");
    assert_eq!((l, c), (2, 3));
    assert!(
        m.contains("a sequence node must have at least a single child node defined"),
        "{m}"
    );

    let (_, _, m) = err("sequence { action [a] }");
    assert!(
        m.contains("expected root node at base of definition"),
        "{m}"
    );

    let (l, c, m) = err("root {\n  action [a]\n");
    assert_eq!((l, c), (1, 6));
    assert!(m.contains("scope character mismatch"), "{m}");

    let (l, c, m) = err("root { action [a] }\nroot [A] { action [b] }\nroot [A] { action [c] }");
    assert_eq!((l, c), (3, 1));
    assert!(
        m.contains("multiple root nodes found with duplicate name 'A'"),
        "{m}"
    );

    let (_, _, m) = err("root { branch [A] }\nroot [A] { branch [B] }\nroot [B] { branch [A] }");
    assert!(
        m.contains("circular dependency found in branch node references: A => B => A"),
        "{m}"
    );

    let (l, c, m) = err("root { action [a] }\n\n  root { action [b] }");
    assert_eq!((l, c), (3, 3));
    assert!(m.contains("expected single unnamed root node"), "{m}");

    let (l, c, m) = err("root {\n  action [a, \"open\n}");
    assert_eq!((l, c), (2, 14));
    assert!(m.contains("unterminated string"), "{m}");

    let (_, _, m) = err("root { repeat [1, 2, 3] { action [a] } }");
    assert!(
        m.contains("invalid number of repeat node iteration count arguments"),
        "{m}"
    );

    let (_, _, m) = err("root { retry [5, 2] { action [a] } }");
    assert!(m.contains("minimum"), "{m}");

    let (_, _, m) = err("root { action [a] while(f) while(g) }");
    assert!(m.contains("duplicate attribute 'WHILE'"), "{m}");
}

#[test]
fn comments_case_and_punctuation_spacing_follow_mistreevous() {
    let a = parse("RoOt{SEQUENCE{Action[a,\"s\"]/* c */Condition[b]}}").unwrap();
    let b =
        parse("root {\n  sequence {\n    action [a, \"s\"]\n    condition [b]\n  }\n}").unwrap();
    assert!(a.same_structure(&b));
    // Mistreevous accepts a trailing comma and an empty argument list.
    assert!(parse("root { repeat [] { action [a,] } }").is_ok());
    // `[` and `(` open argument lists interchangeably.
    assert!(parse("root { action (a) while[f] }").is_ok());
}

fn first_arg(text: &str) -> Arg {
    let t = parse(text).unwrap_or_else(|e| panic!("{e}: {text}"));
    let NodeKind::Action(call) = &t.node(t.children(t.main_root().unwrap())[0]).kind else {
        panic!("expected an action");
    };
    call.args[0].clone()
}

#[test]
fn strings_and_comments_read_as_mistreevous_reads_them() {
    // Comments are stripped before strings are found, even inside a string.
    assert_eq!(
        first_arg("root { action [A, \"x/* y */z\"] }"),
        Arg::Str("xz".into())
    );
    let t = parse("root { sequence { action [A, \"/*\"] action [B, \"*/\"] } }").unwrap();
    let seq = t.children(t.main_root().unwrap())[0];
    assert_eq!(
        t.children(seq).len(),
        1,
        "the comment swallowed the second action"
    );
    // A comment holding a carriage return is not a comment (Mistreevous's regex `.` stops at \r).
    assert!(parse("root { /* a\r\n b */ action [A] }").is_err());
    assert!(parse("root { /* a\n b */ action [A] }").is_ok());
    // Only the first escaped quote is unescaped; other backslashes stay as written.
    assert_eq!(
        first_arg(r#"root { action [A, "\"quoted\""] }"#),
        Arg::Str("\"quoted\\\"".into())
    );
    assert_eq!(
        first_arg(r#"root { action [A, "a\\b"] }"#),
        Arg::Str("a\\\\b".into())
    );
    // The printer writes what it can so that it reads back, and says what it cannot.
    for s in ["plain", "one \" quote", "back\\slash", "*/ alone"] {
        let lit = encode_string(s).unwrap_or_else(|| panic!("{s:?} is expressible"));
        assert_eq!(
            first_arg(&format!("root {{ action [A, {lit}] }}")),
            Arg::Str(s.into())
        );
    }
    for s in ["two \" quotes \"", "ends in \\", "a /* b"] {
        assert_eq!(encode_string(s), None, "{s:?}");
    }
    let mut t = parse("root { action [A, \"x\"] }").unwrap();
    let leaf = t.children(t.main_root().unwrap())[0];
    if let NodeKind::Action(c) = &mut t.get_mut(leaf).unwrap().kind {
        c.args[0] = Arg::Str("say \"hi\" twice \"".into());
    }
    let (node, why) = unprintable(&t).expect("not expressible");
    assert_eq!(node, leaf);
    assert!(why.contains("cannot be written in MDSL"), "{why}");
}

#[test]
fn numbers_read_as_javascript_reads_them() {
    let t = parse("root { action [a, 0x10, 1e2, -0, .5, Infinity] }").unwrap();
    let NodeKind::Action(call) = &t.node(t.children(t.main_root().unwrap())[0]).kind else {
        panic!("expected an action");
    };
    let nums: Vec<f64> = call
        .args
        .iter()
        .map(|a| match a {
            Arg::Number(n) => *n,
            other => panic!("not a number: {other:?}"),
        })
        .collect();
    assert_eq!(nums[..4], [0.0, 100.0, 0.0, 0.5]);
    assert!(nums[4].is_infinite());
    // 1e2 is not an integer to Mistreevous (parseInt reads 1), so it cannot be a count.
    assert!(parse("root { repeat [1e2] { action [a] } }").is_err());
    assert!(parse("root { repeat [5.] { action [a] } }").is_ok());
}

#[test]
fn garbage_never_panics() {
    for text in [
        "",
        "{",
        "}",
        "root",
        "root {",
        "root { }",
        "root { action }",
        "root { action [ }",
        "root { action [a, }",
        "]]]",
        "root { while(f) }",
        "\"",
        "/*",
        "root [",
        "root [a, b] { }",
        "root { branch [] }",
        "root { lotto [-1] { action [a] } }",
        "root { wait [1, 2, 3] }",
        "root { action [a] then succeed }",
        "root { sequence { action [a] } } }",
        "} root {",
        "root { action [a] while(1) }",
        "root { action [a] while(f, g) }",
        "\u{feff}root{action[a]}",
        "root { action [\"a\\",
        "root { condition [c] until(u) then }",
        "root ( a ) { action [b] }",
    ] {
        let _ = parse(text);
    }
}

/// A generated tree shape, turned into a [`Tree`] for round-trip properties.
#[derive(Debug, Clone)]
enum Gen {
    Leaf(NodeKind, Attributes),
    Inner(NodeKind, Attributes, Vec<Gen>),
}

fn name() -> impl Strategy<Value = String> {
    "[A-Za-z_][A-Za-z0-9_]{0,6}".prop_filter("keywords are not names", |s| {
        let reserved = NODE_KEYWORDS
            .iter()
            .chain(ATTRIBUTE_KEYWORDS.iter())
            .chain(["null", "true", "false", "Infinity", "NaN"].iter());
        !reserved.into_iter().any(|k| k.eq_ignore_ascii_case(s))
    })
}

fn arg() -> impl Strategy<Value = Arg> {
    prop_oneof![
        Just(Arg::Null),
        any::<bool>().prop_map(Arg::Bool),
        (-1000i64..1000).prop_map(|n| Arg::Number(n as f64)),
        (-1000i64..1000).prop_map(|n| Arg::Number(n as f64 + 0.25)),
        "[ -~]{0,12}"
            .prop_filter("MDSL can express it", |s| encode_string(s).is_some())
            .prop_map(Arg::Str),
        "[a-z_][a-z0-9_]{0,5}".prop_map(Arg::PropRef),
    ]
}

fn call() -> impl Strategy<Value = Call> {
    (name(), prop::collection::vec(arg(), 0..4)).prop_map(|(n, a)| Call::new(n, a))
}

fn attrs() -> impl Strategy<Value = Attributes> {
    fn guard() -> impl Strategy<Value = Guard> {
        (call(), any::<bool>()).prop_map(|(call, s)| Guard {
            call,
            succeed_on_abort: s,
        })
    }
    (
        prop::option::weighted(0.15, guard()),
        prop::option::weighted(0.15, guard()),
        prop::option::weighted(0.15, call()),
        prop::option::weighted(0.15, call()),
        prop::option::weighted(0.15, call()),
    )
        .prop_map(|(w, u, en, ex, st)| Attributes {
            while_: w,
            until: u,
            entry: en,
            exit: ex,
            step: st,
        })
}

fn count() -> impl Strategy<Value = Count> {
    prop_oneof![
        Just(Count::Unbounded),
        (0u64..50).prop_map(Count::Exactly),
        (0u64..20, 0u64..20).prop_map(|(a, b)| Count::Range(a.min(b), a.max(b))),
    ]
}

fn leaf() -> impl Strategy<Value = Gen> {
    let kind = prop_oneof![
        3 => call().prop_map(NodeKind::Action),
        2 => call().prop_map(NodeKind::Condition),
        1 => count().prop_map(|duration| NodeKind::Wait { duration }),
    ];
    (kind, attrs()).prop_map(|(k, a)| Gen::Leaf(k, a))
}

fn gen_tree() -> impl Strategy<Value = Gen> {
    leaf().prop_recursive(4, 40, 4, |inner| {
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

fn build(tree: &mut Tree, g: &Gen) -> NodeId {
    match g {
        Gen::Leaf(k, a) => {
            let mut n = Node::new(k.clone());
            n.attrs = a.clone();
            tree.alloc(n)
        }
        Gen::Inner(k, a, children) => {
            let mut n = Node::new(k.clone());
            n.attrs = a.clone();
            let id = tree.alloc(n);
            for c in children {
                let cid = build(tree, c);
                tree.attach(id, cid);
            }
            id
        }
    }
}

fn to_tree(main: &Gen, sub: Option<&Gen>) -> Tree {
    let mut t = Tree::new();
    let root = t.alloc(Node::new(NodeKind::Root { name: None }));
    t.add_root(root);
    let body = build(&mut t, main);
    if let Some(sub) = sub {
        // Reach the named root through a branch so the definition stays valid.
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
    } else {
        t.attach(root, body);
    }
    t
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn print_then_parse_gives_the_same_tree(main in gen_tree(), sub in prop::option::of(gen_tree())) {
        let tree = to_tree(&main, sub.as_ref());
        let text = print(&tree);
        let back = parse(&text).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert!(back.same_structure(&tree), "round trip changed the tree:\n{}", text);
        prop_assert_eq!(print(&back), text, "canonical text is not a fixed point");
    }
}
