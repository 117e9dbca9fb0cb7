//! Rendering: known depths, PNG dumps, frames that contain what the scene holds.

use hwmrl_envs::nav::geom::Vec2;
use hwmrl_envs::nav::render::{decode_depth, Frame, PedView, Renderer};
use hwmrl_envs::nav::scene::{Category, Family, Scene};
use hwmrl_envs::nav::{render_to_dir, NavConfig, ObstacleConfig, ObstaclePreset};

fn box_room() -> Scene {
    Scene::single_room("office", 10.0, 10.0)
}

#[test]
fn depth_of_a_known_wall_is_right_to_1cm() {
    let scene = box_room();
    for (size, x, heading) in [(128, 7.3, 0.0f32), (64, 8.05, 0.0), (32, 6.0, 0.0)] {
        let mut r = Renderer::new(&scene, size, 90f32.to_radians(), 0.88, (0.1, 5.0));
        let mut depth = vec![0u16; size * size];
        let mut sem = vec![0u8; size * size];
        r.render(
            Vec2::new(x, 5.0),
            heading,
            &[],
            Frame {
                rgb: None,
                depth: Some(&mut depth),
                semantic: Some(&mut sem),
            },
        );
        let expected = 10.0 - x;
        // Planar depth: every wall pixel of the central rows sees the wall at the same depth.
        for c in [0, size / 4, size / 2, size - 1] {
            let r0 = size / 2;
            let d = decode_depth(depth[r0 * size + c], 0.1, 5.0);
            assert!(
                (d - expected).abs() < 0.01,
                "size {size} col {c}: {d} vs {expected}"
            );
            assert_eq!(sem[r0 * size + c], Category::Wall.id());
        }
        // Bottom rows see the floor, top rows the ceiling.
        assert_eq!(sem[(size - 1) * size + size / 2], Category::Floor.id());
        assert_eq!(sem[size / 2], Category::Ceiling.id());
    }
}

#[test]
fn a_pedestrian_in_front_is_seen_at_its_distance() {
    let scene = box_room();
    let mut r = Renderer::new(&scene, 64, 90f32.to_radians(), 0.88, (0.1, 5.0));
    let (mut depth, mut sem) = (vec![0u16; 64 * 64], vec![0u8; 64 * 64]);
    let ped = PedView {
        pos: Vec2::new(4.0, 5.0),
        radius: 0.25,
        height: 1.7,
        shirt: [200, 0, 0],
    };
    r.render(
        Vec2::new(2.0, 5.0),
        0.0,
        &[ped],
        Frame {
            rgb: None,
            depth: Some(&mut depth),
            semantic: Some(&mut sem),
        },
    );
    // The column through the centre (between columns 31 and 32) hits the near side at ~1.75 m.
    let i = 32 * 64 + 32;
    assert_eq!(sem[i], Category::Person.id());
    let d = decode_depth(depth[i], 0.1, 5.0);
    assert!((d - 1.75).abs() < 0.02, "{d}");
}

#[test]
fn render_to_dir_writes_pngs_for_both_families_and_presets() {
    let dir = std::env::var("NAV_PNG_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| std::env::temp_dir().join("hwmrl-nav-png"));
    for (family, preset) in [
        (Family::Apartment, ObstaclePreset::Static),
        (Family::Apartment, ObstaclePreset::Mild),
        (Family::Hm3d, ObstaclePreset::Dense),
    ] {
        let cfg = NavConfig {
            family,
            obstacles: ObstacleConfig::preset(preset),
            resolution: 64,
            ..Default::default()
        };
        let out = dir.join(format!("{family:?}-{preset:?}").to_lowercase());
        let files = render_to_dir(&cfg, 3, 30, &out).unwrap();
        assert!(files.len() >= 4, "{files:?}");
        for f in &files {
            let img = image::open(f).unwrap();
            assert!(img.width() >= 64);
        }
    }
}

/// PNGs for people to look at: `NAV_PNG_DIR=/tmp/nav cargo test --release --test nav_render
/// -- --ignored`.
#[test]
#[ignore]
fn render_gallery() {
    let dir = std::env::var("NAV_PNG_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| std::env::temp_dir().join("hwmrl-nav-gallery"));
    for family in [Family::Apartment, Family::Hm3d] {
        for preset in [
            ObstaclePreset::Static,
            ObstaclePreset::Mild,
            ObstaclePreset::Dense,
        ] {
            for seed in [10, 11] {
                let cfg = NavConfig {
                    family,
                    obstacles: ObstacleConfig::preset(preset),
                    ..Default::default()
                };
                let out = dir.join(format!("gallery-{family:?}-{preset:?}-{seed}").to_lowercase());
                render_to_dir(&cfg, seed, 200, &out).unwrap();
            }
        }
    }
}
