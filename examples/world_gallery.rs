//! Renders a gallery of views and top-down maps of the built-in scenes into `out/gallery/`.
//!
//! `cargo run --example world_gallery`
use actinf::geometry::Pose2;
use actinf::io::image::{ImageData, write_png};
use actinf::world::topdown::{Overlay, save};
use actinf::world::{CameraConfig, Renderer, scenes};

fn main() -> actinf::Result<()> {
    let dir = std::path::Path::new("out/gallery");
    std::fs::create_dir_all(dir).map_err(|e| actinf::Error::io(dir, e))?;
    let views = [
        ("warehouse", Pose2::new(1.5, 2.3, 0.0)),
        (
            "warehouse",
            Pose2::new(4.25, 2.3, std::f64::consts::FRAC_PI_2),
        ),
        ("warehouse", Pose2::new(9.0, 5.1, 0.0)),
        ("room", Pose2::new(5.0, 4.0, 3.6)),
        ("apartment-train-0", Pose2::new(1.0, 1.0, 0.8)),
        ("apartment-test-0", Pose2::new(1.0, 1.0, 0.8)),
    ];
    let cam = CameraConfig {
        width: 320,
        height: 256,
        ..CameraConfig::default()
    };
    for (i, (name, pose)) in views.iter().enumerate() {
        let scene = scenes::by_name(name)?;
        let r = Renderer::new(&scene, cam)?;
        let f = r.render(pose);
        write_png(
            dir.join(format!("view{i}_{name}.png")),
            f.width,
            f.height,
            &ImageData::Rgb8(f.rgb.clone()),
        )?;
        let sem: Vec<u8> = f.semantic.iter().map(|l| l.wrapping_mul(23)).collect();
        write_png(
            dir.join(format!("view{i}_{name}_sem.png")),
            f.width,
            f.height,
            &ImageData::Gray8(sem),
        )?;
        let ov = Overlay {
            start: Some(pose.position()),
            ..Overlay::default()
        };
        save(&scene, &ov, dir.join(format!("map_{name}.png")))?;
    }
    Ok(())
}
