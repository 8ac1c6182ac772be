//! The nouns a claim may use, taken from the world it is judged in: object types and instances, assets,
//! the scene's locations, the robot and its hand, liquids and dirt, with plurals and a few everyday
//! synonyms (`mug` for a cup, `bin` for a trash can) that apply only when the scene has the thing.

use super::super::world::World;

/// A named location of the scene (`table_area`), for "the robot is at ..." claims.
#[derive(Debug, Clone, PartialEq)]
pub struct Place {
    /// The location's name.
    pub name: String,
    /// Its position `[x, y, z]`.
    pub position: [f64; 3],
    /// The assets the scene places there.
    pub assets: Vec<String>,
}

/// What a noun refers to.
#[derive(Debug, Clone, PartialEq)]
pub enum Noun {
    /// Every object instance of a type, e.g. `cup`.
    Type(String),
    /// One object instance, by name (`cup_1`).
    Instance(String),
    /// Any object at all (`object`, `thing`, `item`).
    Thing,
    /// An asset, by name (`trash_can`).
    Asset(String),
    /// A location of the scene, by name (`table_area`).
    Location(String),
    /// The robot.
    Robot,
    /// The robot's hand or gripper.
    Hand,
    /// Liquid: any (`None`) or a named kind (`coffee`).
    Substance(Option<String>),
    /// Dirt or stains on a surface or an object.
    Dirt,
}

#[derive(Debug, Clone)]
struct Entry {
    words: Vec<String>,
    noun: Noun,
    plural: bool,
}

/// Nouns of one world, matched longest first.
#[derive(Debug, Clone)]
pub struct Vocabulary {
    entries: Vec<Entry>,
    /// Scene names for messages: object types and instances, assets, locations.
    pub names: Vec<String>,
    /// The asset things are thrown away into (a container named like a trash can), if the scene has one.
    pub trash: Option<String>,
}

/// Words that are never a noun on their own even when a scene name ends with them (`trash_can`).
const NOT_A_HEAD: [&str; 8] = ["can", "area", "of", "the", "a", "in", "on", "to"];

/// Kinds of liquid a claim may name.
pub const LIQUIDS: [&str; 6] = ["coffee", "water", "tea", "juice", "milk", "soda"];

fn plurals(word: &str) -> Vec<String> {
    let mut v = vec![format!("{word}s")];
    if word.ends_with('s') || word.ends_with('x') || word.ends_with("ch") || word.ends_with("sh") {
        v.push(format!("{word}es"));
    }
    if let Some(stem) = word.strip_suffix('y') {
        v.push(format!("{stem}ies"));
    }
    v
}

/// Everyday names of things, used when the scene has a thing whose name contains the key.
const SYNONYMS: [(&str, &[&str]); 8] = [
    (
        "trash",
        &[
            "trash",
            "trash can",
            "trash bin",
            "trashcan",
            "bin",
            "garbage",
            "garbage can",
            "garbage bin",
            "waste bin",
            "wastebasket",
            "rubbish bin",
            "dustbin",
        ],
    ),
    ("bucket", &["pail"]),
    (
        "cup",
        &["mug", "coffee cup", "paper cup", "teacup", "tea cup"],
    ),
    (
        "coffee_machine",
        &["coffee maker", "espresso machine", "machine", "brewer"],
    ),
    (
        "cookie_tray",
        &[
            "tray",
            "baking tray",
            "baking sheet",
            "cookie sheet",
            "cookies",
            "cookie",
        ],
    ),
    ("cloth", &["rag", "towel", "wiping cloth", "cleaning cloth"]),
    ("oven", &["oven door"]),
    ("table", &["tabletop", "table top", "table surface"]),
];

impl Vocabulary {
    /// The nouns of `world` and `places`.
    pub fn new(world: &World, places: &[Place]) -> Vocabulary {
        let mut entries = Vec::new();
        let mut names = Vec::new();
        let add = |entries: &mut Vec<Entry>, phrase: &str, noun: Noun, with_plural: bool| {
            let words: Vec<String> = phrase
                .split(['_', ' '])
                .filter(|w| !w.is_empty())
                .map(str::to_lowercase)
                .collect();
            if words.is_empty() {
                return;
            }
            if with_plural {
                let (last, init) = words.split_last().expect("not empty");
                for p in plurals(last) {
                    let mut w = init.to_vec();
                    w.push(p);
                    entries.push(Entry {
                        words: w,
                        noun: noun.clone(),
                        plural: true,
                    });
                }
            }
            entries.push(Entry {
                words,
                noun,
                plural: false,
            });
        };
        let mut types: Vec<&str> = world.objects.iter().map(|o| o.type_name.as_str()).collect();
        types.sort();
        types.dedup();
        for t in &types {
            add(&mut entries, t, Noun::Type(t.to_string()), true);
            names.push(t.to_string());
        }
        for o in &world.objects {
            if !types.contains(&o.name.as_str()) {
                add(&mut entries, &o.name, Noun::Instance(o.name.clone()), false);
                add(
                    &mut entries,
                    &o.name.replace('_', ""),
                    Noun::Instance(o.name.clone()),
                    false,
                );
                names.push(o.name.clone());
            }
        }
        for a in &world.assets {
            add(&mut entries, &a.name, Noun::Asset(a.name.clone()), true);
            names.push(a.name.clone());
        }
        for p in places {
            add(&mut entries, &p.name, Noun::Location(p.name.clone()), false);
            names.push(p.name.clone());
        }
        // The last word of a multi-word name alone (`tray`, `machine`), when no other name ends with it.
        let scene: Vec<(String, Noun)> = entries
            .iter()
            .filter(|e| !e.plural && e.words.len() > 1)
            .filter(|e| !matches!(e.noun, Noun::Instance(_) | Noun::Location(_)))
            .map(|e| (e.words.last().cloned().unwrap_or_default(), e.noun.clone()))
            .collect();
        for (head, noun) in &scene {
            let unique = scene.iter().filter(|(h, _)| h == head).count() == 1;
            let taken = entries
                .iter()
                .any(|e| e.words.len() == 1 && e.words[0] == *head);
            if unique && !taken && !NOT_A_HEAD.contains(&head.as_str()) {
                add(&mut entries, head, noun.clone(), true);
            }
        }
        // Everyday synonyms of scene things.
        for (key, phrases) in SYNONYMS {
            let target = world
                .objects
                .iter()
                .map(|o| (o.type_name.clone(), Noun::Type(o.type_name.clone())))
                .chain(
                    world
                        .assets
                        .iter()
                        .map(|a| (a.name.clone(), Noun::Asset(a.name.clone()))),
                )
                .find(|(n, _)| n.contains(key));
            let Some((_, noun)) = target else { continue };
            for p in phrases {
                let words: Vec<&str> = p.split(' ').collect();
                let taken = entries
                    .iter()
                    .any(|e| e.words.iter().map(String::as_str).eq(words.iter().copied()));
                if !taken {
                    add(&mut entries, p, noun.clone(), !p.ends_with('s'));
                }
            }
        }
        for w in ["robot", "robots", "cafe bot", "mobile manipulator"] {
            add(&mut entries, w, Noun::Robot, false);
        }
        for w in [
            "hand",
            "hands",
            "gripper",
            "grippers",
            "robot hand",
            "robot hands",
            "robotic hand",
            "robot gripper",
            "robotic gripper",
            "robot arm",
            "robotic arm",
            "arm",
            "end effector",
            "grasp",
            "grip",
            "fingers",
        ] {
            add(&mut entries, w, Noun::Hand, false);
        }
        for w in [
            "liquid", "fluid", "drink", "beverage", "contents", "content",
        ] {
            add(&mut entries, w, Noun::Substance(None), true);
        }
        for w in LIQUIDS {
            add(&mut entries, w, Noun::Substance(Some(w.to_string())), false);
        }
        for w in [
            "dirt", "stain", "grime", "smudge", "crumb", "mess", "residue", "spill", "spot",
            "dust", "filth",
        ] {
            add(&mut entries, w, Noun::Dirt, true);
        }
        for w in ["object", "thing", "item"] {
            add(&mut entries, w, Noun::Thing, true);
        }
        entries.sort_by_key(|e| std::cmp::Reverse(e.words.len()));
        let trash = world
            .assets
            .iter()
            .find(|a| {
                ["trash", "garbage", "waste", "rubbish", "bin"]
                    .iter()
                    .any(|k| a.name.contains(k))
            })
            .map(|a| a.name.clone());
        Vocabulary {
            entries,
            names,
            trash,
        }
    }

    /// The noun starting at word `i`: what it refers to, how many words it takes, and whether it is plural.
    pub fn noun_at(&self, words: &[String], i: usize) -> Option<(Noun, usize, bool)> {
        self.entries.iter().find_map(|e| {
            let end = i + e.words.len();
            (end <= words.len() && words[i..end] == e.words[..])
                .then(|| (e.noun.clone(), e.words.len(), e.plural))
        })
    }
}
