//! Renderer tests on the real device (lavapipe on a machine without a GPU), one shared per test binary.

use std::sync::{Mutex, MutexGuard, OnceLock};
use std::time::Instant;

use bt_builder::render::mesh::{unit_mesh, MeshKind};
use bt_builder::render::{
    encode_png, write_png, Camera, Group, IdImage, ObjectId, OffscreenRenderer, Part, Pattern,
    Primitive, RenderError, RenderScene, Shape,
};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

const W: u32 = 160;
const H: u32 = 120;

/// The one offscreen renderer of this test binary (device creation is slow).
fn gpu() -> MutexGuard<'static, OffscreenRenderer> {
    static GPU: OnceLock<Mutex<OffscreenRenderer>> = OnceLock::new();
    GPU.get_or_init(|| {
        let r = OffscreenRenderer::new().unwrap_or_else(|e| panic!("{e}"));
        eprintln!("render tests use adapter {:?}", r.adapter_info());
        Mutex::new(r)
    })
    .lock()
    .unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn render(scene: &RenderScene, camera: &Camera) -> Vec<u8> {
    gpu().render(scene, camera, W, H).expect("render")
}

fn px(img: &[u8], x: u32, y: u32) -> [u8; 4] {
    let i = ((y * W + x) * 4) as usize;
    [img[i], img[i + 1], img[i + 2], img[i + 3]]
}

fn centre(img: &[u8]) -> [u8; 4] {
    px(img, W / 2, H / 2)
}

fn is_red(p: [u8; 4]) -> bool {
    p[0] > 120 && p[0] as u32 > 2 * p[1] as u32 && p[0] as u32 > 2 * p[2] as u32
}

fn is_blue(p: [u8; 4]) -> bool {
    p[2] > 120 && p[2] as u32 > 2 * p[0] as u32 && p[2] > p[1]
}

/// Coffee brown: red over green over blue, clearly warm, not too bright.
fn is_brown(p: [u8; 4]) -> bool {
    let [r, g, b, _] = p.map(|c| c as i32);
    (30..200).contains(&r) && r > g + 8 && g > b && r - b > 30
}

fn floor() -> RenderScene {
    RenderScene::new().with_floor(12.0, 0.5, [0.5, 0.5, 0.5])
}

fn cube(size: f32, x: f32, y: f32, z: f32, rgb: [f32; 3]) -> Primitive {
    Primitive::at(Shape::Box { size: [size; 3] }, x, y, z).with_rgb(rgb[0], rgb[1], rgb[2])
}

const RED: [f32; 3] = [0.8, 0.03, 0.03];
const BLUE: [f32; 3] = [0.03, 0.08, 0.8];

/// Looking along +X from 2.5 m behind the origin, slightly from above.
fn front_camera() -> Camera {
    Camera::look_at(Point3::new(-2.5, 0.0, 1.0), Point3::new(0.0, 0.0, 0.4))
}

#[test]
fn render_has_the_requested_size_and_is_opaque() {
    let img = render(&floor(), &front_camera());
    assert_eq!(img.len(), (W * H * 4) as usize);
    assert!(img.chunks_exact(4).all(|p| p[3] == 255));
    let odd = gpu().render(&floor(), &front_camera(), 37, 23).unwrap();
    assert_eq!(odd.len(), 37 * 23 * 4, "odd widths are unpadded");
}

#[test]
fn render_red_box_in_the_centre_floor_at_the_corners() {
    let empty = render(&floor(), &front_camera());
    let scene = floor().with(cube(0.6, 0.0, 0.0, 0.4, RED));
    let img = render(&scene, &front_camera());
    assert!(is_red(centre(&img)), "centre {:?}", centre(&img));
    assert!(!is_red(centre(&empty)));
    for (x, y) in [(0, 0), (W - 1, 0), (0, H - 1), (W - 1, H - 1)] {
        assert_eq!(
            px(&img, x, y),
            px(&empty, x, y),
            "corner ({x}, {y}) changed"
        );
        assert!(!is_red(px(&img, x, y)));
    }
    // Top corners see the background, bottom corners the floor: they differ.
    assert_ne!(px(&img, 0, 0), px(&img, 0, H - 1));
}

#[test]
fn render_depth_test_near_box_hides_far_box_in_either_order() {
    let near = cube(0.4, -1.0, 0.0, 0.45, BLUE);
    let far = cube(0.8, 1.0, 0.0, 0.4, RED);
    for scene in [floor().with(near).with(far), floor().with(far).with(near)] {
        let img = render(&scene, &front_camera());
        assert!(is_blue(centre(&img)), "centre {:?}", centre(&img));
        assert!(
            img.chunks_exact(4)
                .any(|p| is_red([p[0], p[1], p[2], p[3]])),
            "far box visible around the near one"
        );
    }
}

#[test]
fn render_camera_looking_away_sees_no_red() {
    let scene = floor().with(cube(0.6, 0.0, 0.0, 0.4, RED));
    let away = Camera::look_at(Point3::new(-2.5, 0.0, 1.0), Point3::new(-5.0, 0.0, 0.4));
    let img = render(&scene, &away);
    let red = img
        .chunks_exact(4)
        .filter(|p| is_red([p[0], p[1], p[2], p[3]]))
        .count();
    assert_eq!(red, 0);
}

#[test]
fn render_camera_from_ros_pose_looks_along_its_x_axis() {
    // Identity rotation: +X forward. A 90 degree yaw turns it to look along +Y.
    let cam = Camera::from_pose(&Isometry3::translation(0.0, 0.0, 1.0));
    let v = cam
        .view_matrix()
        .transform_point(&Point3::new(3.0, 0.0, 1.0));
    assert!((v - Point3::new(0.0, 0.0, -3.0)).norm() < 1e-5, "{v}");
    let yawed = Isometry3::from_parts(
        Vector3::new(0.0, 0.0, 1.0).into(),
        UnitQuaternion::from_euler_angles(0.0, 0.0, std::f32::consts::FRAC_PI_2),
    );
    let cam = Camera::from_pose(&yawed);
    let left = cam
        .view_matrix()
        .transform_point(&Point3::new(-1.0, 2.0, 1.0));
    assert!(
        left.z < 0.0 && left.x < 0.0,
        "+Y is ahead and -X is to the left: {left}"
    );

    let scene = floor().with(cube(0.4, 0.0, 2.0, 1.0, RED));
    let img = render(&scene, &cam);
    assert!(is_red(centre(&img)), "centre {:?}", centre(&img));
}

fn cup_scene(with_coffee: bool) -> RenderScene {
    let (radius, height) = (0.05, 0.1);
    let pose = Isometry3::translation(0.0, 0.0, height / 2.0);
    let mut scene = floor().with(
        Primitive::new(Shape::Cup { radius, height }, pose)
            .with_rgb(0.85, 0.83, 0.78)
            .with_gloss(0.6),
    );
    if with_coffee {
        scene.push(Primitive::liquid_in_cup(
            pose,
            radius,
            height,
            0.75,
            [0.2, 0.085, 0.03, 1.0],
        ));
    }
    scene
}

#[test]
fn render_cup_with_coffee_shows_brown_from_above_empty_cup_does_not() {
    let above = Camera::look_at(Point3::new(0.0, 0.0, 0.45), Point3::new(0.0, 0.0, 0.0));
    let count = |img: &[u8]| {
        img.chunks_exact(4)
            .filter(|p| is_brown([p[0], p[1], p[2], p[3]]))
            .count()
    };
    let full = render(&cup_scene(true), &above);
    let empty = render(&cup_scene(false), &above);
    assert!(is_brown(centre(&full)), "centre {:?}", centre(&full));
    assert!(
        count(&full) > (W * H / 50) as usize,
        "brown pixels: {}",
        count(&full)
    );
    assert_eq!(count(&empty), 0, "empty cup centre {:?}", centre(&empty));
    // The inside of the empty cup is darker than its rim seen from above.
    let inside = centre(&empty);
    assert!(inside[0] < 200, "inside {:?}", inside);
}

#[test]
fn render_open_cup_is_open_from_above_and_closed_from_the_side() {
    // From above the inner bottom (darker than the rim) shows; the cup really has no lid.
    let above = Camera::look_at(Point3::new(0.0, 0.0, 0.45), Point3::new(0.0, 0.0, 0.0));
    let img = render(&cup_scene(false), &above);
    let luma = |p: [u8; 4]| p[0] as u32 + p[1] as u32 + p[2] as u32;
    // The rim at 0.05 m radius sits about 0.05 / (0.45 - 0.1) * (H/2) / tan(30 deg) pixels from the centre.
    let rim_px = (0.0475 / 0.35 / (30f32.to_radians().tan()) * (H as f32 / 2.0)) as u32;
    let rim = px(&img, W / 2 + rim_px, H / 2);
    assert!(
        luma(centre(&img)) + 60 < luma(rim),
        "inside {:?} rim {:?}",
        centre(&img),
        rim
    );
}

#[test]
fn render_highlight_brightens_the_target() {
    let plain = render(
        &floor().with(cube(0.6, 0.0, 0.0, 0.4, BLUE)),
        &front_camera(),
    );
    let lit = render(
        &floor().with(cube(0.6, 0.0, 0.0, 0.4, BLUE).highlighted(true)),
        &front_camera(),
    );
    let sum = |p: [u8; 4]| p[0] as u32 + p[1] as u32 + p[2] as u32;
    assert!(sum(centre(&lit)) > sum(centre(&plain)) + 30);
    assert_eq!(px(&lit, 0, 0), px(&plain, 0, 0));
}

#[test]
fn render_translucent_box_blends_half_with_what_is_behind_it() {
    let far = cube(0.8, 1.0, 0.0, 0.4, BLUE);
    let solid = cube(0.4, -1.0, 0.0, 0.45, RED);
    let glass = solid.with_color([0.8, 0.03, 0.03, 0.5]);
    let front = centre(&render(&floor().with(solid).with(far), &front_camera()));
    let behind = centre(&render(&floor().with(far), &front_camera()));
    assert!(is_red(front) && is_blue(behind), "{front:?} {behind:?}");
    for scene in [floor().with(glass).with(far), floor().with(far).with(glass)] {
        let c = centre(&render(&scene, &front_camera()));
        for i in 0..3 {
            let mix = (front[i] as i32 + behind[i] as i32) / 2;
            assert!(
                (c[i] as i32 - mix).abs() <= 3,
                "centre {c:?}: half {front:?} over {behind:?}"
            );
        }
    }
}

#[test]
fn render_is_deterministic() {
    let scene = cafe_scene();
    let cam = cafe_camera();
    let a = render(&scene, &cam);
    let b = render(&scene, &cam);
    assert!(a == b, "two renders of one scene differ");
}

#[test]
fn render_png_round_trip() {
    let img = render(&cafe_scene(), &cafe_camera());
    let bytes = encode_png(W, H, &img).unwrap();
    let decoder = png::Decoder::new(std::io::Cursor::new(&bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (W, H));
    assert_eq!(info.color_type, png::ColorType::Rgba);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    assert!(buf[..info.buffer_size()] == img[..]);

    assert!(matches!(
        encode_png(W, H, &img[4..]),
        Err(RenderError::BadImage(_))
    ));
    assert!(matches!(
        encode_png(0, H, &[]),
        Err(RenderError::BadImage(_))
    ));
}

#[test]
fn render_write_png_replaces_the_file_whole() {
    let dir = std::env::temp_dir().join(format!("bt-render-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("out.png");
    std::fs::write(&path, b"old").unwrap();
    let img = vec![200u8; 4 * 3 * 2];
    write_png(&path, 3, 2, &img).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        encode_png(3, 2, &img).unwrap()
    );
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        names,
        vec![std::ffi::OsString::from("out.png")],
        "no temporary file is left"
    );
    assert!(write_png(&path, 3, 3, &img).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn render_rejects_empty_size() {
    let err = gpu().render(&floor(), &front_camera(), 0, 10).unwrap_err();
    assert!(matches!(err, RenderError::BadImage(_)), "{err}");
}

#[test]
fn render_unit_meshes_face_outwards() {
    for kind in [MeshKind::Cube, MeshKind::Cylinder, MeshKind::Sphere] {
        let m = unit_mesh(kind);
        assert!(!m.indices.is_empty());
        for t in m.indices.chunks_exact(3) {
            let [a, b, c] =
                [t[0], t[1], t[2]].map(|i| Vector3::from(m.vertices[i as usize].position));
            let n = (b - a).cross(&(c - a));
            let centroid = (a + b + c) / 3.0;
            assert!(
                n.dot(&centroid) > 0.0,
                "{kind:?} triangle {t:?} faces inwards"
            );
        }
    }
    let cup = unit_mesh(MeshKind::Cup);
    let inner = cup.vertices.iter().filter(|v| v.occlusion < 0.9).count();
    assert!(inner > 0, "the cup's inside is shaded darker");
}

/// A little cafe: checkered floor, a wooden table with two cups (one with coffee, highlighted as the
/// target), a cookie box and a capsule-shaped pastry, a bucket and a trash can on the floor.
fn cafe_scene() -> RenderScene {
    let mut s = RenderScene::new().with_floor(8.0, 0.5, [0.5, 0.46, 0.4]);
    s.lighting.sun_direction = [0.35, -0.55, 0.75];
    // Two walls behind the table.
    let wall = [0.72, 0.68, 0.6];
    s.push(
        Primitive::at(
            Shape::Box {
                size: [8.0, 0.1, 2.6],
            },
            0.0,
            2.2,
            1.3,
        )
        .with_rgb(wall[0], wall[1], wall[2]),
    );
    s.push(
        Primitive::at(
            Shape::Box {
                size: [0.1, 8.0, 2.6],
            },
            -2.2,
            0.0,
            1.3,
        )
        .with_rgb(wall[0] * 0.95, wall[1] * 0.95, wall[2]),
    );
    let top = 0.75;
    let wood = [0.42, 0.24, 0.12];
    s.push(
        Primitive::at(
            Shape::Box {
                size: [1.2, 0.8, 0.04],
            },
            0.0,
            0.0,
            top - 0.02,
        )
        .with_rgb(wood[0], wood[1], wood[2])
        .with_gloss(0.35),
    );
    for (x, y) in [(-0.52, -0.32), (0.52, -0.32), (-0.52, 0.32), (0.52, 0.32)] {
        s.push(
            Primitive::at(
                Shape::Cylinder {
                    radius: 0.03,
                    length: top - 0.04,
                },
                x,
                y,
                (top - 0.04) / 2.0,
            )
            .with_rgb(0.18, 0.17, 0.16)
            .with_gloss(0.5),
        );
    }
    let (r, h) = (0.045, 0.1);
    let cup_a = Isometry3::translation(0.15, -0.15, top + h / 2.0);
    let cup_b = Isometry3::translation(-0.25, 0.1, top + h / 2.0);
    let ceramic = [0.86, 0.85, 0.82];
    s.push(
        Primitive::new(
            Shape::Cup {
                radius: r,
                height: h,
            },
            cup_a,
        )
        .with_rgb(ceramic[0], ceramic[1], ceramic[2])
        .with_gloss(0.7)
        .highlighted(true),
    );
    s.push(Primitive::liquid_in_cup(
        cup_a,
        r,
        h,
        0.8,
        [0.16, 0.07, 0.025, 1.0],
    ));
    s.push(
        Primitive::new(
            Shape::Cup {
                radius: r,
                height: h,
            },
            cup_b,
        )
        .with_rgb(ceramic[0], ceramic[1], ceramic[2])
        .with_gloss(0.7),
    );
    s.push(
        Primitive::at(
            Shape::Box {
                size: [0.18, 0.12, 0.06],
            },
            0.3,
            0.2,
            top + 0.03,
        )
        .with_rgb(0.75, 0.45, 0.12)
        .with_gloss(0.2),
    );
    s.push(
        Primitive::new(
            Shape::Capsule {
                radius: 0.025,
                length: 0.08,
            },
            Isometry3::from_parts(
                Vector3::new(-0.05, 0.25, top + 0.025).into(),
                UnitQuaternion::from_euler_angles(0.0, std::f32::consts::FRAC_PI_2, 0.4),
            ),
        )
        .with_rgb(0.8, 0.55, 0.25),
    );
    s.push(
        Primitive::at(
            Shape::Cup {
                radius: 0.16,
                height: 0.3,
            },
            0.9,
            1.0,
            0.15,
        )
        .with_rgb(0.12, 0.3, 0.65)
        .with_gloss(0.5),
    );
    s.push(
        Primitive::at(
            Shape::Cup {
                radius: 0.2,
                height: 0.6,
            },
            -1.15,
            -0.55,
            0.3,
        )
        .with_rgb(0.12, 0.3, 0.18)
        .with_gloss(0.3),
    );
    s
}

fn cafe_camera() -> Camera {
    Camera::look_at(Point3::new(1.6, -1.5, 1.75), Point3::new(-0.1, 0.15, 0.55))
        .with_fovy_degrees(50.0)
}

/// Renders the cafe at 640x480, checks it is shaded, reports the time, and writes the image to
/// the path in `RENDER_SAMPLE_PNG` when that is set.
#[test]
fn render_cafe_sample_640x480() {
    let mut gpu = gpu();
    let scene = cafe_scene();
    let cam = cafe_camera();
    let _warm = gpu.render(&scene, &cam, 640, 480).unwrap();
    let start = Instant::now();
    let img = gpu.render(&scene, &cam, 640, 480).unwrap();
    eprintln!("640x480 cafe render: {:?}", start.elapsed());
    assert_eq!(img.len(), 640 * 480 * 4);
    let distinct: std::collections::HashSet<_> = img.chunks_exact(4).collect();
    assert!(distinct.len() > 1000, "a shaded scene, not a flat fill");
    if let Ok(path) = std::env::var("RENDER_SAMPLE_PNG") {
        write_png(std::path::Path::new(&path), 640, 480, &img).unwrap();
    }
}

/// Every entry point of both shaders translates to GLSL ES 3.00 for WebGL2, the strictest target.
#[test]
fn render_shaders_translate_for_webgl2() {
    use wgpu::naga;
    use wgpu::naga::back::glsl;
    let shaders = [
        // Scene, shadow, outline, sky and id pass: vertex and fragment each (shadow: vertex only).
        ("shader.wgsl", include_str!("../app/render/shader.wgsl"), 9),
        ("blit.wgsl", include_str!("../app/render/blit.wgsl"), 3),
    ];
    let options = glsl::Options {
        version: glsl::Version::Embedded {
            version: 300,
            is_webgl: true,
        },
        ..Default::default()
    };
    for (name, source, entry_count) in shaders {
        let module = naga::front::wgsl::parse_str(source)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
        let info = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
        assert_eq!(module.entry_points.len(), entry_count, "{name}");
        for entry in &module.entry_points {
            let pipeline = glsl::PipelineOptions {
                shader_stage: entry.stage,
                entry_point: entry.name.clone(),
                multiview: None,
            };
            let mut out = String::new();
            glsl::Writer::new(
                &mut out,
                &module,
                &info,
                &options,
                &pipeline,
                Default::default(),
            )
            .and_then(|mut w| w.write().map(|_| ()))
            .unwrap_or_else(|e| panic!("{name} {}: {e}", entry.name));
            assert!(out.starts_with("#version 300 es"), "{name} {}", entry.name);
        }
    }
}

/// A box floating above the floor shades the floor where the sun direction puts its shadow, and only there.
#[test]
fn render_floating_box_casts_a_shadow_along_the_sun() {
    let mut lit = floor().with(cube(0.4, 0.0, 0.0, 1.0, RED));
    lit.lighting.sun_direction = [1.0, 0.0, 1.0];
    let mut unshadowed = lit.clone();
    unshadowed.lighting.shadows = false;
    // Looking straight down at (-1, 0, 0), where the sun at 45 degrees from +X drops the box's shadow.
    let cam = Camera::look_at(Point3::new(-1.0, 0.0, 3.0), Point3::new(-1.0, 0.0, 0.0));
    let with = render(&lit, &cam);
    let without = render(&unshadowed, &cam);
    let luma = |p: [u8; 4]| p[0] as u32 + p[1] as u32 + p[2] as u32;
    assert!(
        luma(centre(&with)) + 90 < luma(centre(&without)),
        "{:?} vs {:?}",
        centre(&with),
        centre(&without)
    );
    assert_eq!(
        px(&with, 0, 0),
        px(&without, 0, 0),
        "the floor away from the shadow is unchanged"
    );
}

/// The egui path: a caller-owned renderer and target, then the frame blitted into another pass, gives
/// the same pixels as the offscreen renderer (for Unorm and, within rounding, sRGB output formats).
#[test]
fn render_to_target_and_blit_match_the_offscreen_render() {
    use bt_builder::render::{Blit, Readback, RenderTarget, Renderer};
    let mut gpu = gpu();
    let expected = gpu.render(&cafe_scene(), &cafe_camera(), W, H).unwrap();
    let (device, queue) = (gpu.device().clone(), gpu.queue().clone());
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let renderer = Renderer::with_sample_count(&device, format, 4);
    let mut target = RenderTarget::for_renderer(&device, &renderer, (8, 8));
    assert!(target.ensure_size(&device, (W, H)));
    assert!(!target.ensure_size(&device, (W, H)));
    let mut encoder = device.create_command_encoder(&Default::default());
    renderer.render_to(&mut encoder, &target, &cafe_scene(), &cafe_camera());
    let readback = Readback::copy(&device, &mut encoder, &target.color).unwrap();
    queue.submit([encoder.finish()]);
    assert!(
        readback.wait(&device).unwrap() == expected,
        "render_to matches OffscreenRenderer"
    );

    for out_format in [format, wgpu::TextureFormat::Rgba8UnormSrgb] {
        let out = RenderTarget::new(&device, (W, H), out_format);
        let blit = Blit::new(&device, out_format, 1);
        let bind_group = blit.bind_group(&device, &target.color_view);
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: None,
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &out.color_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            blit.draw(&mut pass, &bind_group);
        }
        let readback = Readback::copy(&device, &mut encoder, &out.color).unwrap();
        queue.submit([encoder.finish()]);
        let got = readback.wait(&device).unwrap();
        let worst = got
            .iter()
            .zip(&expected)
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap();
        let allowed = if out_format.is_srgb() { 1 } else { 0 };
        assert!(worst <= allowed, "{out_format:?}: off by {worst}");
    }
}

/// The one-shot helper opens its own device and produces the same bytes as the shared renderer.
#[test]
fn render_to_rgba_one_shot_matches_the_shared_renderer() {
    let shared = render(&cafe_scene(), &cafe_camera());
    let start = Instant::now();
    let once = bt_builder::render::render_to_rgba(&cafe_scene(), &cafe_camera(), W, H).unwrap();
    eprintln!(
        "one-shot render including device creation: {:?}",
        start.elapsed()
    );
    assert!(once == shared);
}

fn render_ids(scene: &RenderScene, camera: &Camera) -> IdImage {
    gpu().render_ids(scene, camera, W, H).expect("id render")
}

#[test]
fn render_ids_name_the_nearest_primitive_and_line_up_with_the_colours() {
    let (near_id, far_id) = (ObjectId::object(0), ObjectId::object(1));
    let floor_id = ObjectId::new(Group::Scenery, 0, Part::Body);
    let mut scene = floor();
    scene.primitives[0].id = floor_id;
    let scene = scene
        .with(cube(0.8, 1.0, 0.0, 0.4, BLUE).with_id(far_id))
        .with(cube(0.3, -1.0, 0.0, 0.45, RED).with_id(near_id));
    let ids = render_ids(&scene, &front_camera());
    let rgb = render(&scene, &front_camera());
    assert_eq!(
        ids.at(W / 2, H / 2),
        near_id,
        "the near box hides the far one"
    );
    assert!(
        ids.count(|id| id == far_id) > 0,
        "the far box shows around the near one"
    );
    assert_eq!(ids.at(0, 0), ObjectId::NONE, "the sky has no id");
    assert_eq!(ids.at(W / 2, H - 1), floor_id);
    // Every pixel the id pass gives to a box shows that box's colour (edges aside: the colour pass is
    // anti-aliased, the id pass is not), and every red pixel is the near box.
    let (mut near, mut red) = (0, 0);
    for y in 0..H {
        for x in 0..W {
            let id = ids.at(x, y);
            let p = px(&rgb, x, y);
            let inner = (1..=1).all(|d| {
                [
                    (x + d, y),
                    (x.wrapping_sub(d), y),
                    (x, y + d),
                    (x, y.wrapping_sub(d)),
                ]
                .iter()
                .all(|&(a, b)| ids.at(a, b) == id)
            });
            if id == near_id && inner {
                near += 1;
                red += usize::from(is_red(p));
            }
            if is_red(p) {
                assert_eq!(id, near_id, "red pixel ({x}, {y}) has id {id:?}");
            }
        }
    }
    assert!(
        near > 100 && red == near,
        "{red} of {near} near-box pixels are red"
    );
    // Same scene, same ids: the pass is deterministic.
    assert_eq!(render_ids(&scene, &front_camera()), ids);
}

#[test]
fn render_ids_of_translucent_primitives_follow_their_coverage() {
    let far_id = ObjectId::object(1);
    let glass_id = ObjectId::object(2);
    let far = cube(0.8, 1.0, 0.0, 0.4, BLUE).with_id(far_id);
    let glass = |alpha: f32| {
        cube(0.4, -1.0, 0.0, 0.45, RED)
            .with_color([0.8, 0.03, 0.03, alpha])
            .with_id(glass_id)
    };
    let centre_id =
        |alpha| render_ids(&floor().with(far).with(glass(alpha)), &front_camera()).at(W / 2, H / 2);
    assert_eq!(
        centre_id(0.6),
        glass_id,
        "mostly opaque glass takes the pixel"
    );
    assert_eq!(centre_id(0.1), far_id, "faint glass does not");
}

#[test]
fn render_stain_pattern_marks_only_the_pixels_it_covers() {
    // A stained disc seen from above on a white plate: part of it is stain, part clean plate.
    let plate_id = ObjectId::object(0);
    let stain_id = plate_id.with_part(Part::Stain);
    let plate = Primitive::at(Shape::Disc { radius: 0.5 }, 0.0, 0.0, 0.3)
        .with_rgb(0.85, 0.85, 0.82)
        .with_id(plate_id);
    let stain = Primitive::at(Shape::Disc { radius: 0.45 }, 0.0, 0.0, 0.302)
        .with_color([0.24, 0.11, 0.04, 0.9])
        .with_pattern(Pattern::Stain)
        .with_id(stain_id);
    let cam = Camera::look_at(Point3::new(0.0, -0.05, 1.6), Point3::new(0.0, 0.0, 0.3));
    let scene = RenderScene::new().with(plate).with(stain);
    let ids = render_ids(&scene, &cam);
    let (stained, clean) = (
        ids.count(|id| id == stain_id),
        ids.count(|id| id == plate_id),
    );
    assert!(stained > 200, "stain pixels: {stained}");
    assert!(
        clean > 200,
        "clean plate shows between the blotches: {clean}"
    );
    // Where the id pass says stain, the picture is darker than the clean plate.
    let with = render(&scene, &cam);
    let without = render(&RenderScene::new().with(plate), &cam);
    let mut darker = 0;
    for (i, &id) in ids.ids.iter().enumerate() {
        if id == stain_id {
            let sum = |img: &[u8]| (0..3).map(|c| img[4 * i + c] as i32).sum::<i32>();
            darker += usize::from(sum(&with) + 60 < sum(&without));
        }
    }
    assert!(
        darker * 10 >= stained * 9,
        "{darker} of {stained} stain pixels are darker"
    );
}
