//! Checks a claim against the simulated world and says why: every answer lists the facts it rests on
//! (`cup_1 holds 200 ml of coffee`, `cup_2 is in the trash_can`, `the robot is 0.02 m from table_area`).

use super::grammar::{Atom, Claim, Kind, Objects, Pred, Quant, Rel, Subject, Target};
use super::vocab::Place;
use crate::sim::world::{AssetBody, AssetKind, BodyShape, World};
use nalgebra::Point3;
use std::cell::RefCell;

/// Below this many litres a thing holds no liquid.
const NO_LIQUID: f64 = 1e-4;
/// An asset's dirt below this is clean (the wipe scene's documented threshold).
const CLEAN_BELOW: f64 = 0.05;
/// The robot is at a location within this distance of it, metres.
const AT_LOCATION: f64 = 0.15;
/// The robot is at an asset within this distance of its footprint, metres.
const AT_ASSET: f64 = 0.5;
/// The robot is near an asset or an object within this distance, metres.
const ROBOT_NEAR: f64 = 1.0;
/// An object is next to an asset's footprint or another object within this distance, metres.
const OBJECT_NEAR: f64 = 0.3;

/// What a judgement can see: the world, the object in focus, the scene's locations, and (for the
/// misjudgement model) objects the perception believes hold liquid although they do not.
pub struct Facts<'a> {
    /// The world.
    pub world: &'a World,
    /// The object held or last found, which `the cup` refers to first.
    pub focus: Option<usize>,
    /// The scene's locations.
    pub places: &'a [Place],
    /// Objects seen as holding liquid whatever they hold.
    pub believed_full: &'a [usize],
    /// Objects whose liquid or emptiness was looked at, filled in while evaluating.
    pub examined: RefCell<Vec<usize>>,
}

/// A judged claim: whether it holds, and the facts that say so.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Whether the claim holds.
    pub yes: bool,
    /// The facts looked at, in order, without repeats.
    pub evidence: Vec<String>,
}

struct Ev(Vec<String>);

impl Ev {
    fn add(&mut self, s: String) {
        if !self.0.contains(&s) {
            self.0.push(s);
        }
    }
}

/// Checks `claim`; `Err` says why the claim, though understood, does not apply (`the cup is open`).
pub fn evaluate(claim: &Claim, facts: &Facts<'_>) -> Result<Verdict, String> {
    let mut ev = Ev(Vec::new());
    let yes = eval(claim, facts, &mut ev)?;
    Ok(Verdict {
        yes,
        evidence: ev.0,
    })
}

fn eval(claim: &Claim, f: &Facts<'_>, ev: &mut Ev) -> Result<bool, String> {
    match claim {
        Claim::Atom(a) => atom(a, f, ev),
        Claim::Not(c) => Ok(!eval(c, f, ev)?),
        Claim::And(parts) => {
            let mut all = true;
            for p in parts {
                all &= eval(p, f, ev)?;
            }
            Ok(all)
        }
        Claim::Or(parts) => {
            let mut any = false;
            for p in parts {
                any |= eval(p, f, ev)?;
            }
            Ok(any)
        }
    }
}

/// A thing a predicate is said of.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Thing {
    Object(usize),
    Asset(usize),
    Robot,
    Hand,
}

fn asset_index(w: &World, name: &str) -> Result<usize, String> {
    w.assets
        .iter()
        .position(|a| a.name == name)
        .ok_or_else(|| format!("there is no {name} in the scene"))
}

fn place<'a>(f: &'a Facts<'_>, name: &str) -> Result<&'a Place, String> {
    f.places
        .iter()
        .find(|p| p.name == name)
        .ok_or_else(|| format!("there is no location {name} in the scene"))
}

fn atom(a: &Atom, f: &Facts<'_>, ev: &mut Ev) -> Result<bool, String> {
    let single = |t: Thing, ev: &mut Ev| -> Result<bool, String> {
        Ok(holds(t, &a.pred, f, ev)? != a.negated)
    };
    match &a.subject {
        Subject::Asset(name) => single(Thing::Asset(asset_index(f.world, name)?), ev),
        Subject::Robot => single(Thing::Robot, ev),
        Subject::Hand => single(Thing::Hand, ev),
        Subject::Location(l) => {
            let p = place(f, l)?;
            match p.assets.as_slice() {
                [one] => single(Thing::Asset(asset_index(f.world, one)?), ev),
                _ => Err(format!(
                    "{l} holds {} assets; name the one meant",
                    p.assets.len()
                )),
            }
        }
        Subject::Objects(o) => quantified(
            a.quant,
            o,
            f,
            ev,
            &mut |i, ev| Ok(holds(Thing::Object(i), &a.pred, f, ev)? != a.negated),
            a.negated,
        ),
    }
}

fn noun(o: &Objects, plural: bool) -> String {
    let base = match &o.kind {
        Kind::Type(t) => t.clone(),
        Kind::Instance(n) => n.clone(),
        Kind::Any => "object".into(),
    };
    if plural && !matches!(o.kind, Kind::Instance(_)) {
        format!("{base}s")
    } else {
        base
    }
}

/// The instances a set of objects names, before choosing among them.
fn members(o: &Objects, f: &Facts<'_>, ev: &mut Ev) -> Result<Vec<usize>, String> {
    let w = f.world;
    let mut out = Vec::new();
    for i in 0..w.objects.len() {
        let ok = match &o.kind {
            Kind::Type(t) => w.objects[i].type_name == *t,
            Kind::Instance(n) => w.objects[i].name == *n,
            Kind::Any => true,
        };
        if ok {
            out.push(i);
        }
    }
    if o.other {
        // `the other cup`: not the one in focus (or in hand).
        let mine = f.focus.or(w.held.map(|h| h.object));
        out.retain(|i| Some(*i) != mine);
    }
    let mut kept = Vec::new();
    for i in out {
        let mut ok = true;
        for (p, neg) in &o.mods {
            if holds(Thing::Object(i), p, f, ev)? == *neg {
                ok = false;
                break;
            }
        }
        if ok {
            kept.push(i);
        }
    }
    Ok(kept)
}

/// Evaluates `each` over the set `o` with quantifier `q`.
fn quantified(
    q: Quant,
    o: &Objects,
    f: &Facts<'_>,
    ev: &mut Ev,
    each: &mut dyn FnMut(usize, &mut Ev) -> Result<bool, String>,
    negated: bool,
) -> Result<bool, String> {
    let w = f.world;
    let set = members(o, f, ev)?;
    let plural_name = noun(o, true);
    if matches!(q, Quant::The) {
        if let [one] = set.as_slice() {
            return each(*one, ev);
        }
        let preferred = [f.focus, w.held.map(|h| h.object)]
            .into_iter()
            .flatten()
            .find(|i| set.contains(i) && !o.other);
        if let Some(i) = preferred {
            return each(i, ev);
        }
        if set.is_empty() {
            ev.add(format!("there is no {}", describe_set(o)));
            return Ok(false);
        }
        // Several could be meant: the claim holds of one of them (and its denial of none).
        ev.add(format!(
            "{} {plural_name} could be meant ({})",
            set.len(),
            names(w, &set)
        ));
        let mut any = false;
        for &i in &set {
            let holds_of_i = each(i, ev)? != negated;
            any |= holds_of_i;
        }
        return Ok(any != negated);
    }
    let mut count = 0u32;
    for &i in &set {
        if each(i, ev)? {
            count += 1;
        }
    }
    let n = set.len() as u32;
    if n == 0 {
        ev.add(format!("there are no {}", describe_set_plural(o)));
    }
    let yes = match q {
        Quant::The => unreachable!("handled above"),
        Quant::ThePlural => n > 0 && count == n,
        Quant::Some => count > 0,
        Quant::Every => count == n,
        Quant::Both => {
            if n != 2 {
                ev.add(format!("there are {n} {plural_name}, not two"));
            }
            n == 2 && count == 2
        }
        Quant::No => count == 0,
        Quant::NotEvery => count < n,
        Quant::Exactly(k) => count == k,
        Quant::AtLeast(k) => count >= k,
        Quant::AtMost(k) => count <= k,
    };
    if n > 0 {
        ev.add(format!("{count} of {n} {plural_name} so"));
    }
    Ok(yes)
}

fn describe_set(o: &Objects) -> String {
    let mut s = noun(o, false);
    if o.other {
        s = format!("other {s}");
    }
    for (p, neg) in &o.mods {
        s = format!("{s} {}{p}", if *neg { "not " } else { "" });
    }
    s
}

fn describe_set_plural(o: &Objects) -> String {
    let mut s = noun(o, true);
    if o.other {
        s = format!("other {s}");
    }
    for (p, neg) in &o.mods {
        s = format!("{s} {}{p}", if *neg { "not " } else { "" });
    }
    s
}

fn names(w: &World, set: &[usize]) -> String {
    set.iter()
        .map(|&i| w.objects[i].name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Whether object `i` holds liquid as the perception sees it, and whether that is a misjudgement.
fn liquid_seen(f: &Facts<'_>, i: usize) -> (bool, bool) {
    f.examined.borrow_mut().push(i);
    let real = f.world.objects[i].liquid > NO_LIQUID;
    let believed = f.believed_full.contains(&i);
    (real || believed, believed && !real)
}

fn liquid_fact(f: &Facts<'_>, i: usize) -> String {
    let o = &f.world.objects[i];
    let (seen, misjudged) = liquid_seen(f, i);
    if misjudged {
        format!(
            "{} seems to hold liquid (misjudged: the stain on {} looked like liquid)",
            o.name, o.name
        )
    } else if seen {
        format!(
            "{} holds {:.0} ml of {}",
            o.name,
            o.liquid * 1000.0,
            o.liquid_kind
        )
    } else if o.stained {
        format!("{} is empty (stained)", o.name)
    } else {
        format!("{} is empty", o.name)
    }
}

/// Where object `i` is, in words.
fn whereabouts(w: &World, i: usize) -> String {
    if w.held.is_some_and(|h| h.object == i) {
        return "in the robot's hand".into();
    }
    for a in &w.assets {
        if w.is_on(i, a) {
            return format!("on the {}", a.name);
        }
        if w.is_inside(i, a) {
            return format!("in the {}", a.name);
        }
    }
    let p = w.object_pose(i).translation.vector;
    if p.z < 0.05 {
        format!("on the floor at ({:.2}, {:.2})", p.x, p.y)
    } else {
        format!("at ({:.2}, {:.2}, {:.2})", p.x, p.y, p.z)
    }
}

fn located(w: &World, i: usize, a: &AssetBody) -> bool {
    w.is_on(i, a) || w.is_inside(i, a)
}

/// Horizontal distance from a point to an asset's footprint (0 inside it).
fn footprint_distance(a: &AssetBody, p: &Point3<f64>) -> f64 {
    let local = a.pose.inverse() * p;
    let s = a.shape.size();
    match a.shape {
        BodyShape::Box(_) => {
            let dx = (local.x.abs() - s[0] / 2.0).max(0.0);
            let dy = (local.y.abs() - s[1] / 2.0).max(0.0);
            (dx * dx + dy * dy).sqrt()
        }
        BodyShape::Cylinder(_) | BodyShape::Sphere(_) => {
            ((local.x * local.x + local.y * local.y).sqrt() - s[0] / 2.0).max(0.0)
        }
    }
}

fn flat(a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt()
}

fn not_applicable(what: &str, pred: &Pred) -> String {
    format!("\"{pred}\" cannot be said of {what}")
}

/// Whether `pred` holds of `thing`, adding the facts looked at to `ev`.
fn holds(thing: Thing, pred: &Pred, f: &Facts<'_>, ev: &mut Ev) -> Result<bool, String> {
    let w = f.world;
    if let Pred::Not(p) = pred {
        return Ok(!holds(thing, p, f, ev)?);
    }
    match thing {
        Thing::Object(i) => {
            let o = &w.objects[i];
            match pred {
                Pred::Liquid(kind) => {
                    let (seen, misjudged) = liquid_seen(f, i);
                    ev.add(liquid_fact(f, i));
                    Ok(seen && (misjudged || kind.as_ref().is_none_or(|k| *k == o.liquid_kind)))
                }
                Pred::Empty => {
                    let (seen, _) = liquid_seen(f, i);
                    ev.add(liquid_fact(f, i));
                    Ok(!seen)
                }
                Pred::Clean => {
                    ev.add(format!(
                        "{} is {}",
                        o.name,
                        if o.stained { "stained" } else { "not stained" }
                    ));
                    Ok(!o.stained)
                }
                Pred::Open => Err(not_applicable(
                    &format!("{} (it has no door or lid)", o.name),
                    pred,
                )),
                Pred::Held => {
                    ev.add(format!("{} is {}", o.name, whereabouts(w, i)));
                    Ok(w.held.is_some_and(|h| h.object == i))
                }
                Pred::Exists => {
                    ev.add(format!("{} is {}", o.name, whereabouts(w, i)));
                    Ok(true)
                }
                Pred::Rel(rel, target) => object_relation(i, *rel, target, f, ev),
                Pred::Not(p) => Ok(!holds(thing, p, f, ev)?),
            }
        }
        Thing::Asset(j) => {
            let a = &w.assets[j];
            match pred {
                Pred::Liquid(kind) => {
                    let full = a.liquid > NO_LIQUID;
                    ev.add(if full {
                        format!(
                            "the {} holds {:.0} ml of liquid{}",
                            a.name,
                            a.liquid * 1000.0,
                            if kind.is_some() {
                                " (the simulator does not track which)"
                            } else {
                                ""
                            }
                        )
                    } else {
                        format!("the {} holds no liquid", a.name)
                    });
                    Ok(full)
                }
                Pred::Empty => {
                    let there: Vec<usize> =
                        (0..w.objects.len()).filter(|&i| located(w, i, a)).collect();
                    for &i in &there {
                        ev.add(format!("{} is {}", w.objects[i].name, whereabouts(w, i)));
                    }
                    let wet = a.liquid > NO_LIQUID;
                    if wet {
                        ev.add(format!(
                            "the {} holds {:.0} ml of liquid",
                            a.name,
                            a.liquid * 1000.0
                        ));
                    }
                    if there.is_empty() && !wet {
                        ev.add(format!(
                            "nothing is {} the {}",
                            if a.kind == AssetKind::Container {
                                "in"
                            } else {
                                "on"
                            },
                            a.name
                        ));
                    }
                    Ok(there.is_empty() && !wet)
                }
                Pred::Clean => {
                    ev.add(if a.dirt < CLEAN_BELOW {
                        format!("the {} is clean", a.name)
                    } else {
                        format!("the {} is {:.0}% dirty", a.name, a.dirt * 100.0)
                    });
                    Ok(a.dirt < CLEAN_BELOW)
                }
                Pred::Open => {
                    if a.openable {
                        ev.add(format!(
                            "the {} is {}",
                            a.name,
                            if a.open { "open" } else { "closed" }
                        ));
                        Ok(a.open)
                    } else if a.kind == AssetKind::Container {
                        ev.add(format!("the {} is open-topped", a.name));
                        Ok(true)
                    } else {
                        Err(not_applicable(
                            &format!("the {} (it has no door or lid)", a.name),
                            pred,
                        ))
                    }
                }
                _ => Err(not_applicable(
                    &format!("the {} (it is fixed in place)", a.name),
                    pred,
                )),
            }
        }
        Thing::Robot => match pred {
            Pred::Empty => holds(Thing::Hand, pred, f, ev),
            Pred::Rel(rel, target) => robot_relation(*rel, target, f, ev),
            _ => Err(not_applicable("the robot", pred)),
        },
        Thing::Hand => match pred {
            Pred::Empty => {
                match w.held {
                    Some(h) => ev.add(format!("the robot holds {}", w.objects[h.object].name)),
                    None => ev.add("the robot's hand is empty".into()),
                }
                Ok(w.held.is_none())
            }
            _ => Err(not_applicable("the robot's hand", pred)),
        },
    }
}

fn object_relation(
    i: usize,
    rel: Rel,
    target: &Target,
    f: &Facts<'_>,
    ev: &mut Ev,
) -> Result<bool, String> {
    let w = f.world;
    let name = &w.objects[i].name;
    let center = w.object_center(i);
    let held = w.held.is_some_and(|h| h.object == i);
    let at_asset = |a: &AssetBody, ev: &mut Ev| -> bool {
        let here = located(w, i, a) || held;
        let yes = match rel {
            Rel::On | Rel::In | Rel::At => here && !held,
            Rel::Under => {
                !here && a.footprint_contains(&center, 0.0) && center.z < a.top_center().z
            }
            Rel::Near => !here && footprint_distance(a, &center) <= OBJECT_NEAR,
        };
        ev.add(format!("{name} is {}", whereabouts(w, i)));
        yes
    };
    match target {
        Target::Asset(a) => {
            let a = &w.assets[asset_index(w, a)?];
            Ok(at_asset(a, ev))
        }
        Target::Location(l) => {
            let p = place(f, l)?;
            let mut any = false;
            for a in &p.assets {
                let a = &w.assets[asset_index(w, a)?];
                any |= at_asset(a, ev);
            }
            Ok(any)
        }
        Target::Object(q, others) => {
            if !matches!(rel, Rel::Near | Rel::On) {
                return Err(format!(
                    "\"{}\" between two objects is not judged (only next to and on)",
                    Pred::Rel(rel, target.clone())
                ));
            }
            let mut rel_to = |j: usize, ev: &mut Ev| -> Result<bool, String> {
                if j == i {
                    return Ok(false);
                }
                let other = w.object_center(j);
                let yes = match rel {
                    Rel::Near => {
                        flat(&center, &other) <= OBJECT_NEAR
                            && w.held.is_none_or(|h| h.object != i && h.object != j)
                    }
                    _ => {
                        let base = w.object_pose(i) * Point3::origin();
                        let top =
                            w.object_pose(j) * Point3::new(0.0, 0.0, w.objects[j].shape.height());
                        flat(&base, &top) <= w.objects[j].shape.size()[0] / 2.0
                            && (base.z - top.z).abs() < 0.03
                    }
                };
                ev.add(format!(
                    "{name} is {}; {} is {}",
                    whereabouts(w, i),
                    w.objects[j].name,
                    whereabouts(w, j)
                ));
                Ok(yes)
            };
            quantified(*q, others, f, ev, &mut rel_to, false)
        }
    }
}

fn robot_relation(rel: Rel, target: &Target, f: &Facts<'_>, ev: &mut Ev) -> Result<bool, String> {
    let w = f.world;
    let b = w.robot.base;
    let base = Point3::new(b[0], b[1], 0.0);
    if matches!(rel, Rel::On | Rel::Under) {
        return Err(not_applicable("the robot", &Pred::Rel(rel, target.clone())));
    }
    let near = rel == Rel::Near;
    match target {
        Target::Location(l) => {
            let p = place(f, l)?;
            let d = flat(&base, &Point3::new(p.position[0], p.position[1], 0.0));
            ev.add(format!("the robot is {d:.2} m from {l}"));
            Ok(d <= if near { ROBOT_NEAR } else { AT_LOCATION })
        }
        Target::Asset(name) => {
            let a = &w.assets[asset_index(w, name)?];
            let d = footprint_distance(a, &base);
            ev.add(format!("the robot is {d:.2} m from the {name}"));
            let at_place = f.places.iter().find(|p| {
                p.assets.contains(name)
                    && flat(&base, &Point3::new(p.position[0], p.position[1], 0.0)) <= AT_LOCATION
            });
            if let Some(p) = at_place {
                ev.add(format!("the robot is at {}", p.name));
            }
            Ok(at_place.is_some() || d <= if near { ROBOT_NEAR } else { AT_ASSET })
        }
        Target::Object(q, o) => {
            let mut close = |j: usize, ev: &mut Ev| -> Result<bool, String> {
                let d = flat(&base, &w.object_center(j));
                ev.add(format!("the robot is {d:.2} m from {}", w.objects[j].name));
                Ok(d <= ROBOT_NEAR)
            };
            quantified(*q, o, f, ev, &mut close, false)
        }
    }
}
