//! End to end on exact masks: over many light directions and camera poses, the thesis's method
//! with default parameters recovers the light whose visible shadow is the mask.

mod common;
use common::*;
use glam::DVec3;
use std::sync::atomic::AtomicBool;
use umbra::base::angle_between;
use umbra::search::{candidates::shadow_points, estimate_thesis, SearchParams};
use umbra::shadow::CpuScorer;

#[test]
fn default_search_recovers_the_light_from_exact_masks() {
    let mut rng = Rng::new(2024);
    let mesh = box_mesh(DVec3::ONE);
    let a = mesh.object_points();
    assert_eq!(a.len(), 38);
    let mut errors = Vec::new();
    let scenes: usize = std::env::var("UMBRA_SCENES").ok().and_then(|s| s.parse().ok()).unwrap_or(30);
    for scene in 0.. {
        if errors.len() == scenes {
            break;
        }
        let (w, h) = (256, 256);
        let camera_azimuth = rng.range(0.0, 360.0);
        let camera = orbit_camera(rng.range(7.0, 11.0), rng.range(30.0, 65.0), camera_azimuth, 30.0, w, h);
        // Lights whose shadow does not fall straight behind the object as the camera sees it.
        let truth = light(camera_azimuth + rng.range(60.0, 300.0), rng.range(25.0, 75.0));
        let empty = CpuScorer::new(&camera, &mesh, &vec![false; (w * h) as usize]);
        let mask = empty.visible_shadow(truth);
        let visible = mask.iter().filter(|&&m| m).count();
        let cast_image = empty.cast_shadow(truth);
        let cast = cast_image.iter().filter(|&&m| m).count();
        let on_border = (0..(w * h) as usize).any(|i| {
            let (x, y) = (i as u32 % w, i as u32 / w);
            cast_image[i] && (x == 0 || y == 0 || x == w - 1 || y == h - 1)
        });
        // The thesis assumes the shadow is in the frame and not occluded (chapter 4): skip
        // views where it runs off the image or the object hides most of it, which leave the
        // light ambiguous (many lights then cast the same visible shadow).
        if on_border || visible < 2 * cast / 3 {
            continue;
        }
        let scorer = CpuScorer::new(&camera, &mesh, &mask);
        let b = shadow_points(&camera, &mask);
        let est =
            estimate_thesis(&scorer, &a, &b, &SearchParams::default(), &AtomicBool::new(false), &mut |_| {}).unwrap();
        let err = angle_between(est.result.light, truth).to_degrees();
        let init = angle_between(est.initial.light, truth).to_degrees();
        println!("scene {scene}: error {err:.3}° (initial {init:.3}°), IoU {:.4}", est.result.counts.iou());
        if std::env::var("UMBRA_DEBUG").is_ok() {
            for (k, c) in est.caps.iter().enumerate() {
                println!(
                    "  cap {k}: center off truth {:.3}°, alpha {:.3}°, best {:.3}° iou {:.4}, sectors {:?}",
                    angle_between(c.center, truth).to_degrees(),
                    c.alpha_deg,
                    angle_between(c.best.light, truth).to_degrees(),
                    c.best.counts.iou(),
                    c.sectors
                        .iter()
                        .map(|s| (s.sector.phi, s.sector.theta, (s.mean_iou * 1000.0).round() / 1000.0))
                        .collect::<Vec<_>>()
                );
            }
        }
        errors.push(err);
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let max = errors.iter().cloned().fold(0.0, f64::max);
    println!("mean {mean:.3}°, max {max:.3}° over {} scenes", errors.len());
    assert!(mean < 0.3, "mean error {mean}°");
    assert!(max < 1.5, "max error {max}°");
}
