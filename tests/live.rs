//! `umbra live`: the light of a stream, on sequences rendered by `umbra synth --sequence` whose
//! truth is known per frame (a hand-held orbit round a tag36h11 marker and a box, a sun of 0.5°,
//! noise), and the faults a stream has: a light that jumps, a source that is not there, frames
//! of another size, a video cut short.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::DVec3;

fn umbra(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_umbra")).args(args).current_dir(dir).output().expect("runs umbra")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn sequence(dir: &Path, name: &str, frames: &str, extra: &[&str]) -> PathBuf {
    let mut args = vec!["synth", name, "--sequence", "--count", frames, "--seed", "5"];
    args.extend_from_slice(extra);
    let out = umbra(&args, dir);
    assert!(out.status.success(), "synth --sequence failed: {}", text(&out));
    dir.join(name)
}

fn lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object a line"))
        .collect()
}

fn vec3(v: &serde_json::Value) -> Option<DVec3> {
    let a = v.as_array()?;
    Some(DVec3::new(a[0].as_f64()?, a[1].as_f64()?, a[2].as_f64()?))
}

fn deg(a: DVec3, b: DVec3) -> f64 {
    a.angle_between(b).to_degrees()
}

fn live(dir: &Path, seq: &Path, extra: &[&str]) -> (Output, Vec<serde_json::Value>) {
    let out_path = seq.join("out.jsonl");
    let scene = seq.join("scene.toml");
    let frames = seq.join("frames");
    let mut args =
        vec!["live", scene.to_str().unwrap(), "--source", frames.to_str().unwrap(), "--no-window", "--json-lines"];
    args.push(out_path.to_str().unwrap());
    args.extend_from_slice(extra);
    let out = umbra(&args, dir);
    let got = if out_path.exists() { lines(&out_path) } else { Vec::new() };
    (out, got)
}

#[test]
fn a_steady_sun_is_followed_frame_by_frame_within_its_bound() {
    let dir = tempfile::tempdir().unwrap();
    let seq = sequence(dir.path(), "steady", "24", &[]);
    let truth = lines(&seq.join("truth.jsonl"));
    let (out, got) = live(dir.path(), &seq, &[]);
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(got.len(), truth.len(), "one line per frame");
    assert!(!seq.join("out.jsonl.partial").exists(), "the partial file was renamed");
    let tracked = got.iter().filter(|l| l["status"] == "tracked").count();
    let warm = got.iter().filter(|l| l["search"] == "warm").count();
    assert!(tracked >= truth.len() / 2, "only {tracked} frames tracked");
    assert!(warm >= truth.len() / 2, "only {warm} frames warm-started");
    let mut held = 0;
    let mut counted = 0;
    let mut errors = Vec::new();
    for (line, t) in got.iter().zip(&truth) {
        assert_eq!(line["frame"], t["frame"]);
        let true_light = vec3(&t["light"]).unwrap();
        if let Some(light) = vec3(&line["light"]) {
            // Each frame's own estimate, from its own shadow: a warm start within a degree,
            // the whole sky's search (the first frame) within a few.
            let limit = if line["search"] == "warm" { 1.0 } else { 5.0 };
            assert!(deg(light, true_light) < limit, "frame {}: {}° off", line["frame"], deg(light, true_light));
            assert!(line["radius90_deg"].as_f64().is_some() && line["pose"]["R"].is_array());
        }
        let filtered = &line["filtered"];
        if let Some(light) = vec3(&filtered["light"]) {
            let e = deg(light, true_light);
            errors.push(e);
            counted += 1;
            held += usize::from(e <= filtered["radius90_deg"].as_f64().unwrap());
            assert_eq!(filtered["changed"], false, "a steady sun does not change (frame {})", line["frame"]);
        }
        assert!(line["latency_ms"].as_f64().unwrap() > 0.0);
    }
    let last = &errors[errors.len() - 8..];
    let mean = last.iter().sum::<f64>() / last.len() as f64;
    assert!(mean < 0.3, "the filtered light is {mean}° off over the last frames");
    assert!(held as f64 >= 0.8 * counted as f64, "the filtered bound held the truth in {held} of {counted} frames");
    let filtered: Vec<DVec3> = got.iter().rev().take(8).filter_map(|l| vec3(&l["filtered"]["light"])).collect();
    let jitter = filtered.windows(2).map(|w| deg(w[0], w[1])).sum::<f64>() / (filtered.len() - 1) as f64;
    assert!(jitter < 0.1, "frame-to-frame jitter {jitter}°");
}

#[test]
fn a_sudden_change_of_the_sun_is_followed_within_five_frames() {
    let dir = tempfile::tempdir().unwrap();
    let seq = sequence(dir.path(), "sudden", "24", &["--light-path", "sudden"]);
    let truth = lines(&seq.join("truth.jsonl"));
    let jump = truth.iter().position(|t| t["changed"] == true).expect("the sequence has its jump");
    let (out, got) = live(dir.path(), &seq, &[]);
    assert!(out.status.success(), "{}", text(&out));
    let changed: Vec<usize> = got
        .iter()
        .filter(|l| l["filtered"]["changed"] == true)
        .map(|l| l["frame"].as_u64().unwrap() as usize)
        .collect();
    assert!(
        changed.iter().any(|&f| f >= jump && f < jump + 5),
        "the change at frame {jump} was flagged at {changed:?}"
    );
    assert!(changed.iter().all(|&f| f >= jump), "a change flagged before the jump: {changed:?}");
    // The frame of the jump searches the whole sky; the next ones start from its estimate
    // (held back by the filter until the change is confirmed), not from the sky again.
    let global: Vec<u64> =
        got[jump..].iter().filter(|l| l["search"] == "global").map(|l| l["frame"].as_u64().unwrap()).collect();
    assert!(global.len() <= 2, "after the jump at {jump}, whole-sky searches at {global:?}");
    let new_light = vec3(&truth[jump]["light"]).unwrap();
    let followed = vec3(&got[jump + 5]["filtered"]["light"]).unwrap();
    assert!(deg(followed, new_light) < 1.0, "5 frames after the jump the track is {}° off", deg(followed, new_light));
}

#[test]
fn a_stream_s_faults_are_named_and_the_frames_done_kept() {
    let dir = tempfile::tempdir().unwrap();
    let seq = sequence(dir.path(), "faults", "6", &["--camera-path", "static"]);
    let scene = seq.join("scene.toml");
    let scene = scene.to_str().unwrap();
    // No source there.
    let out = umbra(&["live", scene, "--source", "nowhere/*.png", "--no-window"], dir.path());
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(text(&out).contains("--source") && text(&out).contains("no file matches"), "{}", text(&out));
    let out = umbra(&["live", scene, "--source", "camera:x", "--no-window"], dir.path());
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    // A frame of another size is refused, and the others go on.
    let odd = seq.join("frames/000003.png");
    image::RgbImage::new(320, 240).save(&odd).unwrap();
    let (out, got) = live(dir.path(), &seq, &[]);
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(got.len(), 6);
    assert_eq!(got[3]["status"], "refused");
    assert!(got[3]["error"].as_str().unwrap().contains("320 × 240"), "{}", got[3]["error"]);
    assert!(got[4]["light"].is_array() || got[4]["error"].is_string());
    // --max-frames stops early.
    let (out, got) = live(dir.path(), &seq, &["--max-frames", "2"]);
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(got.len(), 2);
    // Per-frame masks that are not there are named, frame by frame.
    let masks = dir.path().join("masks");
    std::fs::create_dir_all(&masks).unwrap();
    let (out, got) = live(dir.path(), &seq, &["--masks", masks.to_str().unwrap(), "--max-frames", "1"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(got[0]["error"].as_str().unwrap().contains("no mask for frame 0"), "{}", got[0]["error"]);
}

#[test]
fn a_video_cut_short_ends_with_a_message_and_the_track_so_far() {
    let have_ffmpeg = Command::new("ffmpeg").arg("-version").output().is_ok_and(|o| o.status.success());
    if !have_ffmpeg {
        assert!(std::env::var("CI").as_deref() != Ok("true"), "CI must install ffmpeg (.ci/run)");
        println!("skipped: ffmpeg not found");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let seq = sequence(dir.path(), "video", "12", &["--camera-path", "static", "--video"]);
    let video = seq.join("video.mp4");
    let scene = seq.join("scene.toml");
    let out_path = seq.join("video.jsonl");
    let run = |source: &Path| {
        umbra(
            &[
                "live",
                scene.to_str().unwrap(),
                "--source",
                source.to_str().unwrap(),
                "--no-window",
                "--json-lines",
                out_path.to_str().unwrap(),
            ],
            dir.path(),
        )
    };
    let out = run(&video);
    assert!(out.status.success(), "{}", text(&out));
    let whole = lines(&out_path);
    assert_eq!(whole.len(), 12, "every frame of the video");
    assert!(whole.iter().filter(|l| l["light"].is_array()).count() >= 8, "lights from the decoded video");
    // The file cut to 60 % of its bytes: the frames before the cut are kept, and it says so.
    let bytes = std::fs::read(&video).unwrap();
    let cut = seq.join("cut.mp4");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let out = run(&cut);
    let said = text(&out);
    assert!(!out.status.success(), "a cut video is an error: {said}");
    assert!(said.contains("cut.mp4"), "{said}");
    assert!(out_path.exists(), "the track so far is written");
}

/// `--record`: the composite of every frame (the box drawn with the filtered light, its
/// shadow as dark as the frame's measured umbra ratio), as numbered images and as a video.
#[test]
fn the_composite_is_recorded_as_images_and_as_a_video() {
    let dir = tempfile::tempdir().unwrap();
    let seq = sequence(dir.path(), "record", "8", &["--camera-path", "static"]);
    let rec = dir.path().join("rec");
    let (out, got) = live(dir.path(), &seq, &["--record", rec.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(got.len(), 8);
    let mut names: Vec<String> =
        std::fs::read_dir(&rec).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, (0..8).map(|i| format!("{i:06}.png")).collect::<Vec<_>>(), "one image a frame");
    // The synthetic shadow is 0.45 of the lit ground; the single route measures it.
    for line in &got {
        let r = line["umbra_ratio"].as_f64().expect("the frame's umbra ratio");
        assert!((r - 0.45).abs() < 0.1, "frame {}: umbra ratio {r}", line["frame"]);
    }
    let last = got.last().unwrap();
    assert!(last["filtered"]["light"].is_array(), "a light by the last frame");
    let frame = image::open(seq.join("frames/000007.png")).unwrap().to_rgb8();
    let drawn = image::open(rec.join("000007.png")).unwrap().to_rgb8();
    assert_eq!(frame.dimensions(), drawn.dimensions());
    // The box and its shadow are drawn over their real counterparts: some pixels change, most
    // of the frame does not, and the changed ones are darker or the object's orange.
    let changed: Vec<(u32, u32)> =
        frame.enumerate_pixels().filter(|(x, y, p)| drawn.get_pixel(*x, *y) != *p).map(|(x, y, _)| (x, y)).collect();
    let n = (frame.width() * frame.height()) as usize;
    assert!(changed.len() > 300 && changed.len() < n / 5, "{} of {n} pixels changed", changed.len());
    assert_eq!(drawn.get_pixel(0, 0), frame.get_pixel(0, 0));

    let have_ffmpeg = Command::new("ffmpeg").arg("-version").output().is_ok_and(|o| o.status.success());
    if !have_ffmpeg {
        assert!(std::env::var("CI").as_deref() != Ok("true"), "CI must install ffmpeg (.ci/run)");
        println!("skipped: the video half, ffmpeg not found");
        return;
    }
    let video = dir.path().join("out/rec.mp4");
    let (out, _) = live(dir.path(), &seq, &["--record", video.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(video.exists() && !dir.path().join("out/rec.mp4.partial").exists(), "renamed when done");
    // The video read back as a stream: its 8 frames, at the scene's size.
    let back = dir.path().join("back.jsonl");
    let out = umbra(
        &[
            "live",
            seq.join("scene.toml").to_str().unwrap(),
            "--source",
            video.to_str().unwrap(),
            "--no-window",
            "--json-lines",
            back.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", text(&out));
    let back = lines(&back);
    assert_eq!(back.len(), 8, "every recorded frame");
    assert!(back.iter().all(|l| l["status"] != "refused"), "frames of the scene's size");
    // A recording where a folder is needed but a file stands is refused before anything runs.
    let taken = dir.path().join("taken");
    std::fs::write(&taken, b"x").unwrap();
    let (out, _) = live(dir.path(), &seq, &["--record", taken.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(text(&out).contains("--record"), "{}", text(&out));
}
