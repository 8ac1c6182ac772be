//! Check images: what the head camera shows a vision-language model at the cafe scene's visual checks,
//! measured with the renderer's own object ids (the id pass draws the same geometry through the same
//! camera, so every pixel says which thing it shows).
//!
//! For every visual check asked while the robot holds a cup, the test renders the image exactly as the
//! model would get it (the deferred question's scene and camera, at `vision::IMAGE_SIZE`) and asserts that
//! the held cup covers a useful part of the image, that at least 95% of it is unoccluded (visible cup
//! pixels / pixels of the cup rendered alone), that the cup with coffee shows its liquid surface (brown,
//! distinct from the cup) and no stain, and that the empty stained cup shows its stain (visibly darker
//! than the clean cup there) and no liquid. Sabotaged scenes (liquid hidden or sunk below the cup's bottom,
//! an occluder in front, the stain removed, the camera turned away) must fail the same checks, so the
//! thresholds measure something.
//!
//! `BT_CHECK_IMAGES_DIR=<dir>` also writes the images there as `check_liquid.png` and `check_stained.png`
//! (the docs' screenshots come from `BT_CHECK_IMAGES_DIR=assets/screenshots cargo test --test integration
//! check_images::`).

use std::sync::{Mutex, MutexGuard, OnceLock};

use bt_builder::format::mdsl;
use bt_builder::render::{
    write_png, Camera, IdImage, ObjectId, OffscreenRenderer, Part, Primitive, RenderScene, Shape,
};
use bt_builder::scene::Scene;
use bt_builder::sim::{scene_of, Deferred, GroundTruth, Setup, SimRun, World};
use bt_builder::vision::IMAGE_SIZE;
use nalgebra::{Isometry3, Vector3};

/// The held cup must cover at least this fraction of the image (about 120 x 120 pixels at 512 x 384:
/// the PickUp's inspect pose holds it about 0.3 m in front of the head camera, its opening towards it).
const MIN_COVERAGE: f64 = 0.075;
/// At least this fraction of the held cup's own pixels must be visible (the arm stays below and beside it).
const MIN_UNOCCLUDED: f64 = 0.95;
/// With liquid, at least this fraction of the visible cup must be its liquid surface.
const MIN_LIQUID: f64 = 0.4;
/// Stained, at least this fraction of the visible cup must be stain.
const MIN_STAIN: f64 = 0.15;
/// Liquid and cup must differ by at least this much in mean 8-bit luma.
const MIN_LIQUID_CONTRAST: f64 = 50.0;
/// Stain pixels must differ from the same pixels without the stain by at least this much (mean 8-bit
/// absolute difference over the channels).
const MIN_STAIN_CONTRAST: f64 = 18.0;

/// The one offscreen renderer of these tests.
fn gpu() -> MutexGuard<'static, OffscreenRenderer> {
    static GPU: OnceLock<Mutex<OffscreenRenderer>> = OnceLock::new();
    GPU.get_or_init(|| Mutex::new(OffscreenRenderer::new().unwrap_or_else(|e| panic!("{e}"))))
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// One visual check asked while the robot held a cup: the view the model gets and what is true.
#[derive(Clone)]
struct CheckView {
    question: String,
    scene: RenderScene,
    camera: Camera,
    held: usize,
    has_liquid: bool,
    stained: bool,
}

impl CheckView {
    fn cup(&self) -> ObjectId {
        ObjectId::object(self.held)
    }
}

/// Runs the shipped cafe tree with a deferring evaluator answered from ground truth and keeps every
/// question asked while a cup is in hand (the first check after each PickUp, and any that follow).
fn check_views() -> Vec<CheckView> {
    static VIEWS: OnceLock<Vec<CheckView>> = OnceLock::new();
    VIEWS
        .get_or_init(|| {
            let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cafe");
            let scene = Scene::load_dir(dir).unwrap();
            let tree = mdsl::parse(&scene.tree("clear_cups").unwrap().text).unwrap();
            let setup = Setup::with_cafe_bot(scene.environment, scene.actions).unwrap();
            let mut run = SimRun::new(&setup, &tree, Box::new(Deferred::new("check")), 1).unwrap();
            let mut views = Vec::new();
            for _ in 0..50 {
                run.run_to_end(20_000);
                let Some(p) = run.waiting().cloned() else {
                    break;
                };
                let w = run.world();
                if let Some(h) = w.held {
                    let o = &w.objects[h.object];
                    views.push(CheckView {
                        question: p.question.text.clone(),
                        scene: p.scene.clone(),
                        camera: p.camera,
                        held: h.object,
                        has_liquid: o.liquid > 1e-4,
                        stained: o.stained,
                    });
                }
                let j = GroundTruth::truth(&p.question, run.world());
                assert!(run.answer(j, None));
            }
            views
        })
        .clone()
}

/// What an image shows of one held cup.
#[derive(Debug, Clone, Copy, Default)]
struct Measure {
    /// Pixels in the image.
    total: usize,
    /// Pixels showing any part of the cup (body, liquid, stain) in the full scene.
    visible: usize,
    /// Pixels of the cup rendered alone (nothing in front of it).
    alone: usize,
    /// Pixels showing the cup's liquid surface.
    liquid: usize,
    /// Pixels showing the cup's stain.
    stain: usize,
    /// Mean luma of the liquid pixels and of the cup's own body pixels (8-bit sRGB).
    liquid_luma: f64,
    body_luma: f64,
    /// Mean colour of the liquid pixels.
    liquid_rgb: [f64; 3],
    /// Mean absolute difference at the stain pixels between the image and the image without the stain.
    stain_contrast: f64,
}

fn luma(p: &[u8]) -> f64 {
    0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64
}

fn ids(scene: &RenderScene, camera: &Camera) -> IdImage {
    let (w, h) = IMAGE_SIZE;
    gpu().render_ids(scene, camera, w, h).expect("id render")
}

fn colour(scene: &RenderScene, camera: &Camera) -> Vec<u8> {
    let (w, h) = IMAGE_SIZE;
    gpu().render(scene, camera, w, h).expect("colour render")
}

/// The scene with only the primitives of `thing`.
fn alone(scene: &RenderScene, thing: ObjectId) -> RenderScene {
    RenderScene {
        primitives: scene
            .primitives
            .iter()
            .filter(|p| p.id.same_thing(thing))
            .copied()
            .collect(),
        lighting: scene.lighting,
    }
}

/// The scene without the primitives whose id is exactly `id`.
fn without(scene: &RenderScene, id: ObjectId) -> RenderScene {
    RenderScene {
        primitives: scene
            .primitives
            .iter()
            .filter(|p| p.id != id)
            .copied()
            .collect(),
        lighting: scene.lighting,
    }
}

fn measure(scene: &RenderScene, camera: &Camera, cup: ObjectId) -> Measure {
    let full = ids(scene, camera);
    let solo = ids(&alone(scene, cup), camera);
    let rgb = colour(scene, camera);
    let liquid_id = cup.with_part(Part::Liquid);
    let stain_id = cup.with_part(Part::Stain);
    let mean = |pick: &dyn Fn(ObjectId) -> bool| {
        let mut sum = [0.0; 3];
        let mut n = 0usize;
        for (i, &id) in full.ids.iter().enumerate() {
            if pick(id) {
                for (c, s) in sum.iter_mut().enumerate() {
                    *s += rgb[4 * i + c] as f64;
                }
                n += 1;
            }
        }
        sum.map(|s| s / n.max(1) as f64)
    };
    let liquid_rgb = mean(&|id| id == liquid_id);
    let body_rgb = mean(&|id| id == cup);
    let stain = full.count(|id| id == stain_id);
    let stain_contrast = if stain > 0 {
        let clean = colour(&without(scene, stain_id), camera);
        let mut d = 0.0;
        for (i, &id) in full.ids.iter().enumerate() {
            if id == stain_id {
                d += (0..3)
                    .map(|c| (rgb[4 * i + c] as f64 - clean[4 * i + c] as f64).abs())
                    .sum::<f64>()
                    / 3.0;
            }
        }
        d / stain as f64
    } else {
        0.0
    };
    Measure {
        total: full.ids.len(),
        visible: full.count_thing(cup),
        alone: solo.count_thing(cup),
        liquid: full.count(|id| id == liquid_id),
        stain,
        liquid_luma: luma(&liquid_rgb.map(|c| c.round() as u8)),
        body_luma: luma(&body_rgb.map(|c| c.round() as u8)),
        liquid_rgb,
        stain_contrast,
    }
}

/// Everything wrong with a check image of a cup that should (not) show liquid and a stain.
fn problems(m: &Measure, has_liquid: bool, stained: bool) -> Vec<String> {
    let mut out = Vec::new();
    let frac = |a: usize, b: usize| a as f64 / b.max(1) as f64;
    if frac(m.visible, m.total) < MIN_COVERAGE {
        out.push(format!(
            "the cup covers {:.1}% of the image (want {:.0}%)",
            100.0 * frac(m.visible, m.total),
            100.0 * MIN_COVERAGE
        ));
    }
    if m.alone == 0 || frac(m.visible, m.alone) < MIN_UNOCCLUDED {
        out.push(format!(
            "{:.0}% of the cup is unoccluded ({} of {} pixels; want {:.0}%)",
            100.0 * frac(m.visible, m.alone),
            m.visible,
            m.alone,
            100.0 * MIN_UNOCCLUDED
        ));
    }
    if has_liquid {
        if frac(m.liquid, m.visible) < MIN_LIQUID {
            out.push(format!(
                "the liquid surface is {} pixels, {:.0}% of the cup (want {:.0}%)",
                m.liquid,
                100.0 * frac(m.liquid, m.visible),
                100.0 * MIN_LIQUID
            ));
        } else {
            let [r, g, b] = m.liquid_rgb;
            if !(r > g && g > b && r - b > 20.0) {
                out.push(format!("the liquid is not brown: mean {:?}", m.liquid_rgb));
            }
            if (m.body_luma - m.liquid_luma).abs() < MIN_LIQUID_CONTRAST {
                out.push(format!(
                    "liquid (luma {:.0}) and cup (luma {:.0}) look alike",
                    m.liquid_luma, m.body_luma
                ));
            }
        }
    } else if m.liquid > 0 {
        out.push(format!(
            "{} liquid pixels in a cup without liquid",
            m.liquid
        ));
    }
    if stained && !has_liquid {
        if frac(m.stain, m.visible) < MIN_STAIN {
            out.push(format!(
                "the stain is {} pixels, {:.1}% of the cup (want {:.0}%)",
                m.stain,
                100.0 * frac(m.stain, m.visible),
                100.0 * MIN_STAIN
            ));
        } else if m.stain_contrast < MIN_STAIN_CONTRAST {
            out.push(format!(
                "the stain changes its pixels by only {:.1} levels (want {MIN_STAIN_CONTRAST})",
                m.stain_contrast
            ));
        }
    } else if !stained && m.stain > 0 {
        out.push(format!("{} stain pixels on a clean cup", m.stain));
    }
    out
}

fn view_with(has_liquid: bool) -> CheckView {
    check_views()
        .into_iter()
        .find(|v| v.has_liquid == has_liquid && (has_liquid || v.stained))
        .unwrap_or_else(|| panic!("no visual check with a held cup (liquid: {has_liquid})"))
}

#[test]
fn every_check_with_a_cup_in_hand_shows_the_cup_clearly_with_its_liquid_or_stain() {
    let views = check_views();
    assert!(
        views.iter().any(|v| v.has_liquid) && views.iter().any(|v| v.stained && !v.has_liquid),
        "the cafe run asks about the coffee cup and the stained empty cup: {:?}",
        views.iter().map(|v| &v.question).collect::<Vec<_>>()
    );
    let mut failures = Vec::new();
    for v in &views {
        let m = measure(&v.scene, &v.camera, v.cup());
        eprintln!(
            "check \"{}\" (object {}, liquid {}, stained {}): {m:?}",
            v.question, v.held, v.has_liquid, v.stained
        );
        for p in problems(&m, v.has_liquid, v.stained) {
            failures.push(format!("\"{}\" (object {}): {p}", v.question, v.held));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    if let Ok(dir) = std::env::var("BT_CHECK_IMAGES_DIR") {
        let (w, h) = IMAGE_SIZE;
        for (name, v) in [
            ("check_liquid.png", view_with(true)),
            ("check_stained.png", view_with(false)),
        ] {
            let path = std::path::Path::new(&dir).join(name);
            write_png(&path, w, h, &colour(&v.scene, &v.camera)).unwrap();
            eprintln!("wrote {}", path.display());
        }
    }
}

#[test]
fn the_check_image_ids_agree_with_its_colours() {
    // The id pass is the colour pass's geometry: liquid-id pixels look like coffee and cup-id pixels look
    // like the pale cup, not like the background or the arm.
    let v = view_with(true);
    let full = ids(&v.scene, &v.camera);
    let rgb = colour(&v.scene, &v.camera);
    let cup = v.cup();
    let (mut liquid, mut brown, mut body, mut pale) = (0, 0, 0, 0);
    for (i, &id) in full.ids.iter().enumerate() {
        let [r, g, b] = [rgb[4 * i], rgb[4 * i + 1], rgb[4 * i + 2]].map(i32::from);
        if id == cup.with_part(Part::Liquid) {
            liquid += 1;
            brown += usize::from(r > g && g > b && r - b > 15 && r < 200);
        } else if id == cup {
            body += 1;
            pale += usize::from((r - b).abs() < 40 && g > 70);
        }
    }
    assert!(liquid > 0 && body > 0, "liquid {liquid}, body {body}");
    assert!(
        brown * 10 >= liquid * 9,
        "{brown} of {liquid} liquid pixels are brown"
    );
    assert!(
        pale * 10 >= body * 8,
        "{pale} of {body} cup pixels are pale"
    );
}

#[test]
fn hiding_or_sinking_the_liquid_leaves_no_liquid_pixels_and_fails_the_check() {
    let v = view_with(true);
    let cup = v.cup();
    let liquid_id = cup.with_part(Part::Liquid);
    assert!(v.scene.primitives.iter().any(|p| p.id == liquid_id));
    // Hidden: no liquid primitive at all.
    let hidden = without(&v.scene, liquid_id);
    let m = measure(&hidden, &v.camera, cup);
    assert_eq!(m.liquid, 0);
    assert!(
        problems(&m, true, false)
            .iter()
            .any(|p| p.contains("liquid surface")),
        "{:?}",
        problems(&m, true, false)
    );
    // Sunk: the liquid disc drawn inside the cup's bottom (4 mm above its outer base, below the inner
    // floor) is hidden by the cup itself, as a misplaced liquid would be.
    let cup_prim = v
        .scene
        .primitives
        .iter()
        .find(|q| q.id == cup)
        .expect("the cup body");
    let Shape::Cup { height, .. } = cup_prim.shape else {
        panic!("the held cup is drawn as a cup");
    };
    let mut sunk = v.scene.clone();
    for p in sunk.primitives.iter_mut().filter(|p| p.id == liquid_id) {
        p.transform = cup_prim.transform
            * nalgebra::Matrix4::new_translation(&Vector3::new(0.0, 0.0, -height / 2.0 + 0.004));
    }
    let m = measure(&sunk, &v.camera, cup);
    assert_eq!(m.liquid, 0, "a liquid below the bottom is not seen");
    assert!(!problems(&m, true, false).is_empty());
}

#[test]
fn an_occluder_in_front_of_the_cup_or_a_camera_turned_away_fails_the_check() {
    let v = view_with(true);
    let cup = v.cup();
    // A box like a forearm, halfway between the camera and the cup.
    let centre = v
        .scene
        .primitives
        .iter()
        .find(|p| p.id == cup)
        .map(|p| p.transform.column(3).xyz())
        .expect("the cup body");
    let eye = v.camera.eye.coords;
    let mid = eye + (centre - eye) * 0.5;
    let mut blocked = v.scene.clone();
    blocked.push(
        Primitive::new(
            Shape::Box {
                size: [0.05, 0.05, 0.05],
            },
            Isometry3::translation(mid.x, mid.y, mid.z),
        )
        .with_rgb(0.2, 0.2, 0.2),
    );
    let m = measure(&blocked, &v.camera, cup);
    assert!(
        problems(&m, true, false)
            .iter()
            .any(|p| p.contains("unoccluded")),
        "{m:?}"
    );
    // Turned away: the cup is not in the picture at all.
    let mut away = v.camera;
    away.target = away.eye - (away.target - away.eye);
    let m = measure(&v.scene, &away, cup);
    assert_eq!(m.visible, 0);
    assert!(problems(&m, true, false)
        .iter()
        .any(|p| p.contains("covers")));
}

#[test]
fn removing_the_stain_fails_the_check_of_the_stained_cup() {
    let v = view_with(false);
    let cup = v.cup();
    let stain_id = cup.with_part(Part::Stain);
    assert!(v.scene.primitives.iter().any(|p| p.id == stain_id));
    let m = measure(&without(&v.scene, stain_id), &v.camera, cup);
    assert_eq!(m.stain, 0);
    assert!(problems(&m, false, true)
        .iter()
        .any(|p| p.contains("stain")));
    // And the clean cup with coffee shows no stain pixels at all.
    let c = view_with(true);
    assert_eq!(measure(&c.scene, &c.camera, c.cup()).stain, 0);
}

/// The cafe scene's empty cup (`cup_2`) with `hidden` as its hidden properties, drawn by the simulator's
/// world-to-picture conversion, and a camera looking down into it from above the table.
fn stained_cup_view(hidden: serde_json::Value) -> (RenderScene, Camera, ObjectId) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cafe");
    let scene = Scene::load_dir(dir).unwrap();
    let mut value = scene.environment.to_value();
    value["simulation"]["instances"]["cup_2"]["hidden"] = hidden;
    let env = bt_builder::scene::Environment::from_value(value).unwrap();
    let setup = Setup::with_cafe_bot(env, scene.actions).unwrap();
    let world = World::build(&setup.env, setup.robot.clone(), &setup.skills).unwrap();
    let i = world.object_index("cup_2").unwrap();
    let c = world.object_center(i);
    let camera = Camera::look_at(
        nalgebra::Point3::new(c.x as f32 - 0.12, c.y as f32, c.z as f32 + 0.3),
        nalgebra::Point3::new(c.x as f32, c.y as f32, c.z as f32 - 0.03),
    )
    .with_fovy_degrees(35.0);
    (scene_of(&world, None), camera, ObjectId::object(i))
}

/// Mean absolute colour change (8-bit, over the channels) the stain makes on the cup's pixels.
fn stain_change(hidden: serde_json::Value) -> f64 {
    let (scene, camera, cup) = stained_cup_view(hidden);
    let stain_id = cup.with_part(Part::Stain);
    let clean = without(&scene, stain_id);
    let cup_px = ids(&clean, &camera);
    let (a, b) = (colour(&scene, &camera), colour(&clean, &camera));
    let mut d = 0.0;
    let mut n = 0usize;
    for (i, id) in cup_px.ids.iter().enumerate() {
        if id.same_thing(cup) {
            d += (0..3)
                .map(|c| (a[4 * i + c] as f64 - b[4 * i + c] as f64).abs())
                .sum::<f64>()
                / 3.0;
            n += 1;
        }
    }
    assert!(n > 1000, "the cup shows only {n} pixels");
    d / n as f64
}

#[test]
fn a_stain_of_strength_zero_draws_no_stain_pixels() {
    let count = |hidden| {
        let (scene, camera, cup) = stained_cup_view(hidden);
        ids(&scene, &camera).count(|id| id == cup.with_part(Part::Stain))
    };
    let plain = count(serde_json::json!({ "contains_liquid": false, "stained": true }));
    assert!(plain > 200, "the default stain shows only {plain} pixels");
    let zero = count(serde_json::json!({
        "contains_liquid": false, "stained": true, "stain_strength": 0.0
    }));
    assert_eq!(zero, 0, "strength 0 still draws {zero} stain pixels");
}

#[test]
fn a_stronger_stain_changes_the_cup_more_than_a_weaker_one() {
    let at = |s: f64| {
        stain_change(serde_json::json!({
            "contains_liquid": false, "stained": true, "stain_strength": s
        }))
    };
    let (weak, strong) = (at(0.25), at(1.0));
    assert!(weak > 0.0, "a weak stain changes nothing");
    assert!(
        strong > weak * 1.5,
        "strength 1 changes the cup by {strong:.2} levels, strength 0.25 by {weak:.2}"
    );
    // Without a strength the stain looks as it always did: as strength 1.
    let absent = stain_change(serde_json::json!({ "contains_liquid": false, "stained": true }));
    assert!((absent - strong).abs() < 1e-9, "{absent} vs {strong}");
}

#[test]
fn a_blue_stain_colour_makes_the_stain_pixels_bluer() {
    // Blueness (blue minus the mean of red and green) of the stain pixels.
    let blueness = |hidden| {
        let (scene, camera, cup) = stained_cup_view(hidden);
        let px = ids(&scene, &camera);
        let rgb = colour(&scene, &camera);
        let mut sum = 0.0;
        let mut n = 0usize;
        for (i, &id) in px.ids.iter().enumerate() {
            if id == cup.with_part(Part::Stain) {
                let p = &rgb[4 * i..4 * i + 3];
                sum += p[2] as f64 - (p[0] as f64 + p[1] as f64) / 2.0;
                n += 1;
            }
        }
        assert!(n > 200, "only {n} stain pixels");
        sum / n as f64
    };
    let brown = blueness(serde_json::json!({ "contains_liquid": false, "stained": true }));
    let blue = blueness(serde_json::json!({
        "contains_liquid": false, "stained": true, "stain_color": "#2060ff"
    }));
    assert!(
        blue > brown + 20.0,
        "blue stain blueness {blue:.1}, default {brown:.1}"
    );
}
