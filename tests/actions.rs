//! Action definitions: the paper's JSON5 form, the structured fields, the JSON5 reader.

use bt_builder::actions::json5::{self, Value};
use bt_builder::actions::{ActionSet, ArgRole, DefKind, Formula, Predicate};

/// The shape the paper's public code ships: descriptions in `//` comments after "Node", "" values,
/// trailing commas after the last member and after the last list.
const PAPER_FORM: &str = r#"{
    "Actions": [
        {
            "Node": "PickUp", //Navigate the robot to @location, look at @object, and grasp it from @asset.
            "@object":"",
            "@asset":"",
            "@location":"",
        },
        {
            "Node": "ThrowAway", //Navigate the robot to @location, then throw @object into @asset.
            "@object":"",
            "@asset":"",
            "@location":"",
        }
    ],
    "Conditions": [
        {
            "Node": "VisualCheck", //Invoke a vision language model. This node returns true if a vision system confirms that @true_situation is satisfied.
            "@true_situation":"",
        },
        {
            "Node": "GoalCheck", //Verify the completion of the BT.
            "@ultimate_goal":"",
            "@where_to_check_goal":"",
        }
    ],
}"#;

#[test]
fn papers_form_loads_with_descriptions_and_argument_order() {
    let set = ActionSet::from_json5(PAPER_FORM).unwrap();
    assert_eq!(
        set.names(),
        ["PickUp", "ThrowAway", "VisualCheck", "GoalCheck"]
    );
    let pick = set.get("PickUp").unwrap();
    assert_eq!(pick.kind, DefKind::Action);
    assert_eq!(
        pick.description,
        "Navigate the robot to @location, look at @object, and grasp it from @asset."
    );
    let args: Vec<(&str, ArgRole)> = pick
        .args
        .iter()
        .map(|a| (a.name.as_str(), a.role))
        .collect();
    assert_eq!(
        args,
        [
            ("object", ArgRole::Object),
            ("asset", ArgRole::Asset),
            ("location", ArgRole::Location)
        ]
    );
    assert_eq!(pick.signature(), "PickUp [@object, @asset, @location]");
    assert_eq!(pick.pos.line, 4);
    assert!(pick.preconditions.is_empty() && pick.effects.is_empty());

    let vc = set.get("VisualCheck").unwrap();
    assert_eq!(vc.kind, DefKind::Condition);
    assert!(vc
        .description
        .starts_with("Invoke a vision language model."));
    assert_eq!(vc.args[0].name, "true_situation");
    assert_eq!(vc.args[0].role, ArgRole::Text);

    let gc = set.get("GoalCheck").unwrap();
    let roles: Vec<ArgRole> = gc.args.iter().map(|a| a.role).collect();
    assert_eq!(roles, [ArgRole::Text, ArgRole::Location]);
    assert_eq!(set.actions().count(), 2);
    assert_eq!(set.conditions().count(), 2);
}

fn shipped(path: &str) -> ActionSet {
    let text = std::fs::read_to_string(format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    ActionSet::from_json5(&text).unwrap_or_else(|e| panic!("{path}:{e}"))
}

#[test]
fn cafe_end_to_end_definitions() {
    let set = shipped("scenes/cafe/actions.json5");
    assert_eq!(
        set.names(),
        [
            "PickUp",
            "PourIntoBucket",
            "ThrowAway",
            "VisualCheck",
            "GoalCheck"
        ]
    );
    for name in ["PickUp", "PourIntoBucket", "ThrowAway"] {
        let d = set.get(name).unwrap();
        let args: Vec<&str> = d.args.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(args, ["object", "asset", "location"], "{name}");
        assert!(
            d.description.starts_with("Navigate the robot to @location"),
            "{name}"
        );
        // These navigate themselves: robot_at is an effect, not a precondition.
        assert!(d
            .effects
            .iter()
            .any(|e| e.to_string() == "robot_at(@location)"));
        assert!(!d
            .preconditions
            .iter()
            .any(|p| p.to_string().contains("robot_at")));
    }
    let pick = set.get("PickUp").unwrap();
    assert_eq!(
        pick.preconditions[0].to_string(),
        "hand_empty or holding(@object)"
    );
    assert!(matches!(&pick.preconditions[0], Formula::Or(xs) if xs.len() == 2));
    let throw = set.get("ThrowAway").unwrap();
    assert_eq!(throw.preconditions[0].to_string(), "holding(@object)");
    assert!(set
        .get("PourIntoBucket")
        .unwrap()
        .description
        .contains("should only appear after"));
    let gc = set.get("GoalCheck").unwrap();
    assert_eq!(gc.kind, DefKind::Condition);
    assert_eq!(
        gc.args.iter().map(|a| a.name.as_str()).collect::<Vec<_>>(),
        ["ultimate_goal", "where_to_check_goal"]
    );
    assert_eq!(gc.args[1].role, ArgRole::Location);
    assert_eq!(set.get("VisualCheck").unwrap().args.len(), 1);
}

#[test]
fn cafe_general_definitions() {
    let set = shipped("assets/actions/cafe_general.json5");
    assert_eq!(
        set.names(),
        [
            "GoTo",
            "PickUp",
            "Place",
            "Pour",
            "Wipe",
            "PushButton",
            "ThrowAway",
            "Open",
            "Close",
            "VisualCheck",
            "GoalCheck"
        ]
    );
    let goto = set.get("GoTo").unwrap();
    assert_eq!(goto.description, "Navigate the robot to @location.");
    assert_eq!(goto.effects[0].to_string(), "robot_at(@location)");
    for d in set.actions().filter(|d| d.name != "GoTo") {
        assert!(
            d.preconditions
                .iter()
                .any(|p| p.to_string().contains("robot_at(@location)")),
            "{} can only occur after the robot is at @location",
            d.name
        );
        assert!(
            d.description.contains("This action can only occur after"),
            "{}",
            d.name
        );
    }
    let open = set.get("Open").unwrap();
    assert_eq!(open.args.len(), 2);
    assert_eq!(open.effects[0].atom.predicate, Predicate::AssetOpen);
}

#[test]
fn structured_fields_and_comment_placement() {
    let text = r#"
    // file comment
    {
      Actions: [
        { Node: 'Fetch',
          // Go and get @thing from @where.
          '@thing': '', '@where': '',
          arg_roles: { '@thing': 'object', '@where': 'location' },
          preconditions: ['hand_empty', 'not asset_open("oven") or robot_at(kitchen)'],
          effects: ['holding(@thing)', 'robot_at(@where)'],
          speed: 0.5,
        },
        { /* Takes a picture. */ Node: "Snap", description: "Photographs the scene." },
        { Node: "Wave" },
      ],
    }"#;
    let set = ActionSet::from_json5(text).unwrap();
    let f = set.get("Fetch").unwrap();
    assert_eq!(f.description, "Go and get @thing from @where.");
    assert_eq!(f.args[0].role, ArgRole::Object);
    assert_eq!(f.args[1].role, ArgRole::Location);
    assert_eq!(f.preconditions.len(), 2);
    assert_eq!(
        f.preconditions[1].to_string(),
        "not asset_open(oven) or robot_at(kitchen)"
    );
    assert_eq!(f.effects[1].to_string(), "robot_at(@where)");
    assert_eq!(f.extra.get("speed"), Some(&serde_json::json!(0.5)));
    assert_eq!(
        set.get("Snap").unwrap().description,
        "Photographs the scene."
    );
    assert_eq!(set.get("Wave").unwrap().description, "");
    assert!(set.conditions().next().is_none());
}

#[test]
fn comment_before_node_is_the_fallback_description() {
    let set = ActionSet::from_json5(r#"{"Conditions": [{ /* Is it raining? */ "Node": "Rain" }]}"#)
        .unwrap();
    assert_eq!(set.get("Rain").unwrap().description, "Is it raining?");
}

fn error_of(text: &str) -> (u32, u32, String) {
    let e = ActionSet::from_json5(text).unwrap_err();
    (e.line, e.col, e.message)
}

#[test]
fn errors_carry_line_and_column() {
    let (l, c, m) = error_of("{\n  \"Actions\": [\n    { \"Node\": \"A\" \"@x\": \"\" }\n  ]\n}");
    assert_eq!((l, c), (3, 19), "{m}");
    assert!(m.contains("expected ',' or '}'"), "{m}");

    let (l, c, m) = error_of("{\"Actions\": [{\"Node\": \"A\n\"}]}");
    assert_eq!((l, c), (1, 25), "{m}");
    assert!(m.contains("line break inside a string"));

    let (l, c, m) = error_of("{\"Actions\": [{\"Node\": \"A\"}, {\"Node\": \"A\"}]}");
    assert_eq!((l, c), (1, 30));
    assert!(m.contains("defined twice"));

    let (l, c, m) = error_of("{\n\"Actions\": [\n  {\"@x\": \"\"}]}");
    assert_eq!((l, c), (3, 3));
    assert!(m.contains("no \"Node\""));

    // A precondition error points into the string.
    let (l, c, m) = error_of(
        "{\"Actions\": [{\"Node\": \"A\", \"@o\": \"\",\n  \"preconditions\": [\"holdin(@o)\"]}]}",
    );
    assert_eq!((l, c), (2, 22), "{m}");
    assert!(m.contains("unknown predicate 'holdin'"));

    let (_, _, m) = error_of("{\"Actions\": [{\"Node\": \"A\", \"effects\": [\"holding(@o)\"]}]}");
    assert!(m.contains("'@o' is not an argument of A"), "{m}");

    let (_, _, m) =
        error_of("{\"Actions\": [{\"Node\": \"A\", \"effects\": [\"robot_at(x, y)\"]}]}");
    assert!(m.contains("robot_at takes 1 argument, not 2"), "{m}");

    let (l, c, m) = error_of("{\"Actions\": [\n/* never closed");
    assert_eq!((l, c), (2, 1));
    assert!(m.contains("unterminated /* comment"));

    let (_, _, m) = error_of("[1, 2]");
    assert!(m.contains("must be an object"));
    let (_, _, m) = error_of("{}");
    assert!(m.contains("\"Actions\""));
    let (_, _, m) = error_of("");
    assert!(m.contains("empty document"));
}

#[test]
fn json5_values() {
    let doc = json5::parse(
        "{ unquoted: 'single \\'quoted\\'', hex: 0xFF, neg: -0x10, plus: +1, lead: .5, trail: 5., \
         exp: 1e3, inf: -Infinity, nan: NaN, esc: \"\\x41\\u0042\\uD83D\\uDE00\\n\\0\", cont: 'a\\\nb', \
         list: [1, 2, ], $dollar_1: null, t: true, }",
    )
    .unwrap();
    let v = &doc.value;
    let num = |k: &str| match &v.get(k).unwrap().value.value {
        Value::Number(n) => *n,
        other => panic!("{k}: {other:?}"),
    };
    let s = |k: &str| v.get(k).unwrap().value.value.as_str().unwrap().to_string();
    assert_eq!(s("unquoted"), "single 'quoted'");
    assert_eq!(num("hex"), 255.0);
    assert_eq!(num("neg"), -16.0);
    assert_eq!(num("plus"), 1.0);
    assert_eq!(num("lead"), 0.5);
    assert_eq!(num("trail"), 5.0);
    assert_eq!(num("exp"), 1000.0);
    assert_eq!(num("inf"), f64::NEG_INFINITY);
    assert!(num("nan").is_nan());
    assert_eq!(s("esc"), "AB\u{1F600}\n\0");
    assert_eq!(s("cont"), "ab");
    assert_eq!(
        v.get("list").unwrap().value.value.as_array().unwrap().len(),
        2
    );
    assert_eq!(v.get("$dollar_1").unwrap().value.value, Value::Null);
    assert_eq!(v.get("t").unwrap().value.value, Value::Bool(true));
    assert_eq!(v.to_json()["hex"], serde_json::json!(255));
    assert_eq!(v.to_json()["nan"], serde_json::Value::Null);
}

#[test]
fn json5_rejects_what_json5_rejects() {
    for (text, needle) in [
        ("[01]", "leading zeros"),
        ("[1,,2]", "expected a value"),
        ("{a b}", "expected ':'"),
        ("[\"\\1\"]", "escapes"),
        ("[0x]", "hexadecimal"),
        ("[1e]", "exponent"),
        ("[abc]", "strings need quotes"),
        ("[1] 2", "after the end"),
        ("[1.2.3]", "after a number"),
        ("{\"a\": 1", "unclosed '{'"),
    ] {
        let e = json5::parse(text).unwrap_err();
        assert!(e.message.contains(needle), "{text}: {}", e.message);
    }
    let deep = "[".repeat(100_000);
    let e = json5::parse(&deep).unwrap_err();
    assert!(e.message.contains("nesting deeper"));
}

#[test]
fn json5_keeps_comments_after_members() {
    let doc = json5::parse("{\n  a: 1, // one\n  // still about a\n  b: 2 /* two */\n}").unwrap();
    let a = doc.value.get("a").unwrap();
    let texts: Vec<&str> = a
        .value
        .comments_after
        .iter()
        .map(|c| c.text.as_str())
        .collect();
    assert_eq!(texts, ["one", "still about a"]);
    assert_eq!((a.key_pos.line, a.key_pos.col), (2, 3));
    let b = doc.value.get("b").unwrap();
    assert_eq!(b.value.comments_after[0].text, "two");
    assert!(b.value.comments_after[0].block);
}
