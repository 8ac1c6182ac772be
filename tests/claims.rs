//! Ground-truth perception reads claims (issue 12, part 3): a table of phrasings, as the paper and VLMs
//! phrase visual checks, with their truth in world states reached by running the real simulator (the cafe
//! at the start, after picking up the coffee cup, with one cup thrown away, with all cups in the trash
//! can; the coffee, wipe and cookies scenes at their start and end), and the misjudgement model over every
//! phrasing about the liquid of a stained empty cup.

use bt_builder::exec::State;
use bt_builder::format::mdsl;
use bt_builder::scene::Scene;
use bt_builder::sim::{
    GroundTruth, Judgement, Misjudging, Perception, PerceptionSpec, Question, Setup, SimRun,
};

fn setup_of(name: &str) -> (Setup, Scene) {
    let dir = format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    let scene = Scene::load_dir(&dir).unwrap_or_else(|e| panic!("{name}: {e}"));
    let setup = Setup::with_cafe_bot(scene.environment.clone(), scene.actions.clone()).unwrap();
    (setup, scene)
}

/// Runs `tree` (MDSL) in the scene with ground truth until it succeeds; the run keeps the world.
fn run_to(setup: &Setup, tree: &str) -> SimRun {
    let tree = mdsl::parse(tree).unwrap();
    let mut run = SimRun::with_truth(setup, &tree, 1).unwrap();
    let out = run.run_to_end(20_000);
    assert_eq!(out.root, State::Succeeded, "{out:?}: {:?}", run.errors());
    run
}

/// The scene's shipped tree run to its end.
fn shipped(name: &str, tree: &str) -> SimRun {
    let (setup, scene) = setup_of(name);
    run_to(&setup, &scene.tree(tree).unwrap().text)
}

/// A second of simulated waiting: the world at the start, settled by physics.
const START: &str = "root { wait [1000] }";

/// The answer the scene's ground truth gives to `text` in `run`'s world, as `Y`, `N` or `?` (cannot
/// judge), asked as the simulator asks it (the focus is the object in hand).
fn answer(run: &SimRun, text: &str) -> (char, String) {
    let mut p = PerceptionSpec::Truth.build(&run.setup().env, 1);
    let w = run.world();
    let q = Question {
        text: text.into(),
        focus: w.held.map(|h| h.object),
    };
    match p.judge(&q, w) {
        Judgement::Yes(r) => ('Y', r),
        Judgement::No(r) => ('N', r),
        Judgement::CannotJudge(r) => ('?', r),
        Judgement::Pending => ('P', String::new()),
    }
}

/// Checks every row of `table` in every state; reports all mismatches at once.
fn check(states: &[(&str, &SimRun)], table: &[(&str, &str)]) -> usize {
    let mut wrong = Vec::new();
    for (text, expected) in table {
        assert_eq!(expected.len(), states.len(), "row {text:?}");
        for ((state, run), want) in states.iter().zip(expected.chars()) {
            let (got, why) = answer(run, text);
            if got != want {
                wrong.push(format!(
                    "{text:?} in {state}: expected {want}, got {got}: {why}"
                ));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "{} wrong:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
    table.len()
}

/// Cafe phrasings; columns: start, after PickUp of the coffee cup (cup_1), cup_1 poured out and thrown
/// away, all cups in the trash can (the shipped tree's end).
const CAFE: &[(&str, &str)] = &[
    // The liquid in "the cup" (the cup in hand; with none in hand, any cup in view).
    ("the cup is empty", "YNYY"),
    ("the cup is not empty", "NYNN"),
    ("The cup isn't empty.", "NYNN"),
    ("the cup contains liquid", "YYNN"),
    ("the cup does not contain liquid", "NNYY"),
    ("the cup contains coffee", "YYNN"),
    ("the cup contains water", "NNNN"),
    ("The cup has been emptied", "YNYY"),
    ("No liquid remains in the cup", "NNYY"),
    ("There is no liquid in the cup.", "NNYY"),
    ("There is liquid in the cup", "YYNN"),
    ("the cup is full", "YYNN"),
    ("the cup is full of coffee", "YYNN"),
    ("the cup has coffee in it", "YYNN"),
    ("the cup has nothing in it", "YNYY"),
    ("Is the cup empty?", "YNYY"),
    ("Does the cup contain liquid?", "YYNN"),
    ("has the cup been emptied?", "YNYY"),
    ("The cup is emptied", "YNYY"),
    ("the cup is no longer full", "NNYY"),
    ("the cup has no coffee in it", "NNYY"),
    ("the cup is empty of liquid", "YNYY"),
    ("the cup is free of liquid", "YNYY"),
    ("the cup is filled with coffee", "YYNN"),
    ("it is not the case that the cup is empty", "NYNN"),
    ("the cup contains a liquid", "YYNN"),
    ("The cup is not filled with any liquid", "NNYY"),
    ("the cup has no liquid left in it", "NNYY"),
    ("The mug is empty", "YNYY"),
    ("Visually check that the cup is empty", "YNYY"),
    ("  the cup is empty  ", "YNYY"),
    // Holding.
    ("the robot is holding a cup", "NYNN"),
    ("the robot is holding the cup", "NYNN"),
    ("the robot is not holding anything", "YNYY"),
    ("the robot's hand is empty", "YNYY"),
    ("the gripper is empty", "YNYY"),
    ("the robot holds nothing", "YNYY"),
    ("the cup is in the robot's hand", "NYNN"),
    ("the cup is in the gripper", "NYNN"),
    ("cup in hand", "NYNN"),
    ("a cup is being held by the robot", "NYNN"),
    ("cup_1 is being held by a robot hand", "NYNN"),
    ("cup_2 is held by the robot", "NNNN"),
    ("the robot has a cup in its hand", "NYNN"),
    ("nothing is in the robot's hand", "YNYY"),
    ("the robot is empty-handed", "YNYY"),
    ("is there a cup in the robot's hand?", "NYNN"),
    ("the robot is holding no cup", "YNYY"),
    ("the robot isn't holding the cup", "YNYY"),
    ("the robot does not hold anything in its hand", "YNYY"),
    ("the held cup contains coffee", "NYNN"),
    ("the cup in the robot's hand contains liquid", "NYNN"),
    ("the cup in hand is full", "NYNN"),
    ("The robot is holding a cup that contains coffee", "NYNN"),
    ("the robot is carrying the cup with coffee", "NYNN"),
    // The table.
    ("there are no cups on the table", "NNNY"),
    ("There are no cups left on the table.", "NNNY"),
    ("The table is clear of cups.", "NNNY"),
    ("THE TABLE IS CLEAR OF CUPS", "NNNY"),
    ("No cups remain on the table", "NNNY"),
    ("no cup is on the table", "NNNY"),
    ("none of the cups are on the table", "NNNY"),
    ("There isn't any cup on the table", "NNNY"),
    ("There aren't any cups on the table anymore.", "NNNY"),
    ("no cups are left on the table", "NNNY"),
    ("no cups on the table", "NNNY"),
    ("neither cup is on the table", "NNNY"),
    ("Check whether there are no cups on the table", "NNNY"),
    ("All cups have been removed from the table", "NNNY"),
    ("The cups are off the table", "NNNY"),
    ("the cups are not on the table", "NNNY"),
    ("the table does not have any cups on it", "NNNY"),
    ("the table has no cups on it", "NNNY"),
    ("the table is empty", "NNNY"),
    ("the table is clear", "NNNY"),
    ("nothing is on the table", "NNNY"),
    ("there are cups on the table", "YYYN"),
    ("there is a cup on the table", "YYYN"),
    ("There's still a cup on the table.", "YYYN"),
    ("at least one cup is on the table", "YYYN"),
    ("any cup is on the table", "YYYN"),
    ("all cups are on the table", "YNNN"),
    ("all of the cups are on the table", "YNNN"),
    ("every cup is on the table", "YNNN"),
    ("both cups are on the table", "YNNN"),
    ("two cups are on the table", "YNNN"),
    ("there are two cups on the table", "YNNN"),
    ("the table has two cups on it", "YNNN"),
    ("more than one cup is on the table", "YNNN"),
    ("not all cups are on the table", "NYYY"),
    ("at most one cup is on the table", "NYYY"),
    ("fewer than two cups are on the table", "NYYY"),
    ("one cup is on the table", "NYYN"),
    ("exactly one cup is on the table", "NYYN"),
    ("there are three cups on the table", "NNNN"),
    ("the cup is on the table", "YNYN"),
    ("the cup is not on the table", "NYNY"),
    ("the coffee cup is on the table", "YNYN"),
    ("the cup is under the table", "NNNN"),
    // Which cup: the other one, the one on the table, the empty one.
    ("the other cup is on the table", "YYYN"),
    ("the other cup is in the robot's hand", "NNNN"),
    ("the other cup is empty", "YYYY"),
    ("the other cup contains liquid", "YNNN"),
    ("The cup on the table contains coffee", "YNNN"),
    ("the cup on the table is empty", "YYYN"),
    ("the cup that is on the table is empty", "YYYN"),
    ("the empty cup is on the table", "YYYN"),
    ("the stained cup is on the table", "YYYN"),
    ("a cup with coffee is on the table", "YNNN"),
    ("a cup without liquid is on the table", "YYYN"),
    ("cup_2 is on the table", "YYYN"),
    ("cup 2 is on the table", "YYYN"),
    ("cup_1 is next to cup_2", "YNNY"),
    // The trash can.
    ("the cup is in the trash can", "NNYY"),
    ("the cup is not in the trash can", "YYNN"),
    ("cup_1 is in the trash can", "NNYY"),
    ("all cups are in the trash can", "NNNY"),
    ("are all cups in the trash can?", "NNNY"),
    ("both cups are in the trash", "NNNY"),
    ("both of the cups are in the trash can", "NNNY"),
    ("each cup is in the trash can", "NNNY"),
    ("the cups are in the trash can", "NNNY"),
    ("every cup has been thrown away", "NNNY"),
    ("the cups have been thrown away", "NNNY"),
    ("all the cups have been thrown in the trash can", "NNNY"),
    ("a cup has been thrown away", "NNYY"),
    ("some cups are in the trash can", "NNYY"),
    ("the trash can contains a cup", "NNYY"),
    ("the trash can is not empty", "NNYY"),
    ("the trash can is empty", "YYNN"),
    ("there is nothing in the trash can", "YYNN"),
    ("the trash bin has no cups in it", "YYNN"),
    ("no cup is in the trash can", "YYNN"),
    ("the trash can contains two cups", "NNNY"),
    ("there are two cups in the trash can", "NNNY"),
    ("there is exactly one cup in the trash can", "NNYN"),
    ("the trash can is open", "YYYY"),
    // The bucket.
    ("the bucket is empty", "YYNN"),
    ("the pail is empty", "YYNN"),
    ("no liquid is in the bucket", "YYNN"),
    ("the bucket contains coffee", "NNYY"),
    ("the bucket has liquid in it", "NNYY"),
    ("there is liquid in the bucket", "NNYY"),
    ("coffee has been poured into the bucket", "NNYY"),
    ("The bucket isn't empty", "NNYY"),
    // Where the robot is.
    ("the robot is at the table", "NYNY"),
    ("the robot is at table_area", "NYNY"),
    ("the robot is in the table area", "NYNY"),
    ("the robot is at the trash can", "NNYN"),
    ("the robot is not at the bucket", "YYYY"),
    // Clean and stained.
    ("the cup is clean", "YYYY"),
    ("the cup is stained", "YNYY"),
    ("cup_2 is dirty", "YYYY"),
    ("the table is clean", "YYYY"),
    ("the table is dirty", "NNNN"),
    // Several claims at once.
    ("cup_2 is empty and on the table", "YYYN"),
    ("cup_1 is in the trash can or in the robot's hand", "NYYY"),
    (
        "either cup_1 is in the trash can or cup_1 is in the robot's hand",
        "NYYY",
    ),
    ("there are 2 cups", "YYYY"),
    ("There are no cups.", "NNNN"),
    // Outside the grammar: the paper's placeholders and things the scene does not have.
    ("Visually check either A or B was completed", "????"),
    ("Visually check if A was completed", "????"),
    ("Object1 is being held by a robot hand", "????"),
    ("the moon is full of cheese", "????"),
];

#[test]
fn the_cafe_claims_hold_as_the_simulated_world_says_in_four_states() {
    let (setup, scene) = setup_of("cafe");
    let start = run_to(&setup, START);
    let picked = run_to(
        &setup,
        "root { action [PickUp, \"cup_1\", \"table\", \"table_area\"] }",
    );
    let one_away = run_to(
        &setup,
        "root { sequence { action [PickUp, \"cup_1\", \"table\", \"table_area\"] \
         action [PourIntoBucket, \"cup\", \"bucket\", \"bucket_area\"] \
         action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"] } }",
    );
    let cleared = run_to(&setup, &scene.tree("clear_cups").unwrap().text);
    let n = check(
        &[
            ("the start", &start),
            ("the state after picking up cup_1", &picked),
            ("the state with cup_1 thrown away", &one_away),
            ("the state with all cups in the trash can", &cleared),
        ],
        CAFE,
    );
    assert!(n >= 150, "{n} phrasings");
}

#[test]
fn the_coffee_wipe_and_cookie_scenes_are_judged_at_their_start_and_end() {
    let (coffee, _) = setup_of("coffee");
    let coffee_start = run_to(&coffee, START);
    let coffee_end = shipped("coffee", "make_coffee");
    check(
        &[("the start", &coffee_start), ("the end", &coffee_end)],
        &[
            ("the cup on the table contains coffee", "NY"),
            ("the cup contains coffee", "NY"),
            ("the cup is empty", "YN"),
            ("the mug is full of coffee", "NY"),
            ("No coffee is in the cup", "YN"),
            ("there is a cup of coffee on the table", "NY"),
            ("the cup is on the counter", "YN"),
            ("the cup is on the table", "NY"),
            ("the cup is on the coffee machine", "NN"),
            ("the coffee machine has a cup on it", "NN"),
            ("the counter is empty", "NY"),
            ("the robot is holding the cup", "NN"),
            ("the robot is at the table", "NY"),
            ("the robot is at machine_area", "NN"),
        ],
    );
    let (wipe, _) = setup_of("wipe");
    let wipe_start = run_to(&wipe, START);
    let wipe_end = shipped("wipe", "wipe_table");
    check(
        &[("the start", &wipe_start), ("the end", &wipe_end)],
        &[
            ("the table is clean", "NY"),
            ("The table has been wiped clean", "NY"),
            ("the table is dirty", "YN"),
            ("the table isn't dirty", "NY"),
            ("the table is not clean", "YN"),
            ("there is no dirt on the table", "NY"),
            ("the table has stains", "YN"),
            ("the table is spotless", "NY"),
            ("The table surface is clean.", "NY"),
            ("the table's top is clean", "NY"),
            ("the counter is clean", "YY"),
            ("the cloth is on the counter", "YY"),
            ("the rag is in the robot's hand", "NN"),
            ("the robot is holding the cloth", "NN"),
            ("the robot is at the counter", "NN"),
            ("the robot is at the table", "NY"),
        ],
    );
    let (cookies, _) = setup_of("cookies");
    let cookies_start = run_to(&cookies, START);
    let cookies_end = shipped("cookies", "take_out_cookies");
    check(
        &[("the start", &cookies_start), ("the end", &cookies_end)],
        &[
            ("the cookie tray is on the table", "NY"),
            ("the cookies are on the table", "NY"),
            ("the tray is in the oven", "YN"),
            ("the cookie tray is out of the oven", "NY"),
            ("the cookie tray has been taken out of the oven", "NY"),
            ("the oven is open", "NN"),
            ("the oven isn't open", "YY"),
            ("the oven is closed", "YY"),
            ("the oven door is closed", "YY"),
            ("the oven is empty", "NY"),
            ("the robot is holding the cookie tray", "NN"),
            ("the robot is at the oven", "NN"),
            ("the robot is at the table", "NY"),
            ("The cookies are baked", "??"),
        ],
    );
}

#[test]
fn answers_carry_their_evidence_and_cannot_judge_says_what_was_understood() {
    let (setup, _) = setup_of("cafe");
    let start = run_to(&setup, START);
    let (a, why) = answer(&start, "all cups contain liquid");
    assert_eq!(a, 'N');
    assert!(why.contains("cup_1 holds 200 ml of coffee"), "{why}");
    assert!(why.contains("cup_2 is empty (stained)"), "{why}");
    assert!(
        why.contains("read as: every cup is holding liquid"),
        "{why}"
    );
    let (a, why) = answer(&start, "there are no cups on the table");
    assert_eq!(a, 'N');
    assert!(
        why.contains("cup_1 is on the table") && why.contains("cup_2 is on the table"),
        "{why}"
    );
    let (a, why) = answer(&start, "Object1 is being held by a robot hand");
    assert_eq!(a, '?');
    assert!(why.contains("\"object1\""), "names the unknown word: {why}");
    assert!(
        why.contains("held") && why.contains("robot hand"),
        "names what it understood: {why}"
    );
    let (a, why) = answer(&start, "Visually check either A or B was completed");
    assert_eq!(a, '?');
    assert!(why.contains("one of two claims"), "{why}");
    assert!(why.contains("\"completed\""), "{why}");
}

/// Phrasings of one fact about the stained empty cup in hand (cup_2): its liquid or emptiness.
const ABOUT_THE_STAINED_CUP: &[&str] = &[
    "the cup contains liquid",
    "the cup is empty",
    "the cup is not empty",
    "The cup isn't empty.",
    "No liquid remains in the cup",
    "The cup has been emptied",
    "there is liquid in the cup",
    "the cup contains coffee",
    "the cup is full",
    "cup_2 has nothing in it",
    "Is the cup empty?",
    "the held cup is empty",
    "the cup in the robot's hand contains no liquid",
];

#[test]
fn misjudging_turns_every_phrasing_about_the_stained_cups_liquid_at_the_rate_set() {
    let (setup, _) = setup_of("cafe");
    let run = run_to(
        &setup,
        "root { action [PickUp, \"cup_2\", \"table\", \"table_area\"] }",
    );
    let w = run.world();
    let q = |text: &str| Question {
        text: text.into(),
        focus: w.held.map(|h| h.object),
    };
    let yes = |j: &Judgement| match j {
        Judgement::Yes(_) => true,
        Judgement::No(_) => false,
        other => panic!("{other:?}"),
    };
    for text in ABOUT_THE_STAINED_CUP {
        let truth = GroundTruth::for_scene(&setup.env).judge_world(&q(text), w);
        let always = Misjudging::for_scene(1.0, 7, &setup.env).judge(&q(text), w);
        let never = Misjudging::for_scene(0.0, 7, &setup.env).judge(&q(text), w);
        assert_eq!(yes(&never), yes(&truth), "{text}: rate 0 is the truth");
        assert_ne!(yes(&always), yes(&truth), "{text}: rate 1 always misjudges");
        let (Judgement::Yes(r) | Judgement::No(r)) = &always else {
            unreachable!()
        };
        assert!(r.contains("misjudged: the stain on cup_2"), "{text}: {r}");
    }
    // Claims about other things are never misjudged.
    for text in [
        "the cup is in the robot's hand",
        "there are no cups on the table",
        "cup_1 contains coffee",
        "the bucket is empty",
        "the cup is stained",
    ] {
        let truth = GroundTruth::for_scene(&setup.env).judge_world(&q(text), w);
        let always = Misjudging::for_scene(1.0, 7, &setup.env).judge(&q(text), w);
        assert_eq!(always, truth, "{text}");
    }
    // A rate of 0.3: about 30% of seeded evaluators misjudge, the same ones every time.
    let flips = |seeds: std::ops::Range<u64>| -> Vec<bool> {
        seeds
            .map(|seed| {
                let mut m = Misjudging::for_scene(0.3, seed, &setup.env);
                !yes(&m.judge(&q("the cup is empty"), w))
            })
            .collect()
    };
    let a = flips(0..400);
    assert_eq!(a, flips(0..400), "deterministic from the seed");
    let rate = a.iter().filter(|f| **f).count() as f64 / a.len() as f64;
    assert!((0.22..=0.38).contains(&rate), "misjudged {rate}");
    // The spec string builds the same evaluator.
    let mut from_spec = PerceptionSpec::parse("misjudge:1")
        .unwrap()
        .build(&setup.env, 3);
    assert!(!yes(&from_spec.judge(&q("the cup is empty"), w)));
    // Every question is one draw: over many questions, one evaluator misjudges about 30% of them.
    let mut m = Misjudging::for_scene(0.3, 11, &setup.env);
    let n = (0..400)
        .filter(|_| !yes(&m.judge(&q("No liquid remains in the cup"), w)))
        .count();
    assert!((88..=152).contains(&n), "{n} of 400");
}

#[test]
fn perception_specs_parse_to_one_factory() {
    assert_eq!(
        PerceptionSpec::parse("truth").unwrap(),
        PerceptionSpec::Truth
    );
    assert_eq!(
        PerceptionSpec::parse("misjudge:0.25").unwrap(),
        PerceptionSpec::Misjudge(0.25)
    );
    assert_eq!(
        PerceptionSpec::parse("vlm").unwrap(),
        PerceptionSpec::Vlm(None)
    );
    assert_eq!(PerceptionSpec::parse("ask").unwrap(), PerceptionSpec::Ask);
    assert!(PerceptionSpec::parse("misjudge:2")
        .unwrap_err()
        .contains("between 0 and 1"));
    assert!(PerceptionSpec::parse("oracle")
        .unwrap_err()
        .contains("truth, misjudge"));
    assert!(PerceptionSpec::parse("scripted:/nonexistent/x.json")
        .unwrap_err()
        .contains("cannot read"));
    assert_eq!(
        PerceptionSpec::Truth.with_misjudge(0.5).unwrap(),
        PerceptionSpec::Misjudge(0.5)
    );
    assert!(PerceptionSpec::Ask.with_misjudge(0.5).is_err());
    for s in ["truth", "misjudge:0.25", "vlm", "ask"] {
        assert_eq!(PerceptionSpec::parse(s).unwrap().to_string(), s);
    }
    let (setup, _) = setup_of("cafe");
    assert_eq!(PerceptionSpec::Ask.build(&setup.env, 1).name(), "person");
    assert_eq!(PerceptionSpec::Truth.build(&setup.env, 1).name(), "truth");
}
