//! `umbra._umbra`: the compiled half of the Python package. It wraps `umbra::pipeline` and
//! nothing else, and speaks JSON with the Python half (`umbra/__init__.py`), which turns it into
//! dicts and objects: the values are exactly those `umbra estimate --json` and `umbra pose
//! --json` write.
//!
//! A search runs on its own thread with the GIL released; the calling thread wakes every 50 ms
//! to let Python handle signals, and a KeyboardInterrupt sets the search's cancel flag.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use umbra::pipeline::{self, EstimateRequest, PolarityChoice, PrepareOptions, ScorerChoice};
use umbra::search::{Method, METHOD_NAMES};

create_exception!(_umbra, InputError, PyValueError, "Bad input: the message names the file and the field.");

/// An error of the library as a Python exception: input errors carry (message, file, field).
fn to_py(err: umbra::Error) -> PyErr {
    match &err {
        umbra::Error::Input { file, field, message } => {
            InputError::new_err((err.to_string(), file.display().to_string(), field.clone(), message.clone()))
        }
        umbra::Error::Read { path, .. } => {
            InputError::new_err((err.to_string(), path.display().to_string(), String::new(), err.to_string()))
        }
        umbra::Error::Cancelled => PyKeyboardInterrupt::new_err("cancelled"),
        _ => PyRuntimeError::new_err(err.to_string()),
    }
}

/// Runs `work` on its own thread with the GIL released, honouring Ctrl-C through `cancel`.
fn run_cancellable<T: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> umbra::Result<T> + Send + 'static,
) -> PyResult<T> {
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&cancel);
    let (tx, rx) = std::sync::mpsc::channel();
    let handle = std::thread::spawn(move || {
        let _ = tx.send(work(&flag));
    });
    // The receiver moves into each GIL-free wait and back out (it is Send, not Sync).
    let mut rx = rx;
    loop {
        let (back, received) = py.detach(move || {
            let received = rx.recv_timeout(Duration::from_millis(50));
            (rx, received)
        });
        rx = back;
        match received {
            Ok(outcome) => {
                let _ = handle.join();
                return outcome.map_err(to_py);
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                if let Err(interrupt) = py.check_signals() {
                    cancel.store(true, Ordering::Relaxed);
                    // The search checks the flag between batches: wait for it to stop.
                    let _ = py.detach(move || rx.recv());
                    let _ = handle.join();
                    return Err(interrupt);
                }
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                let _ = handle.join();
                return Err(PyRuntimeError::new_err("the search thread stopped without an answer (a panic)"));
            }
        }
    }
}

/// A mask given as an array: 8-bit gray as a mask file's pixels.
fn gray_from_array(mask: &PyReadonlyArray2<'_, u8>) -> PyResult<image::GrayImage> {
    let shape = mask.shape();
    let (h, w) = (shape[0], shape[1]);
    let pixels: Vec<u8> = mask.as_array().iter().copied().collect();
    image::GrayImage::from_raw(w as u32, h as u32, pixels)
        .ok_or_else(|| InputError::new_err(("mask: not a 2-D array", "mask", "mask", "not a 2-D array")))
}

/// `estimate` of the Python package: the result file as JSON text.
#[pyfunction]
#[pyo3(signature = (scene, mask_name=None, mask_array=None, method=None, preset=None, alpha_deg=None, r=None, s=None, m=None, n=None, scorer="cpu", mask_polarity=None))]
#[allow(clippy::too_many_arguments)]
fn estimate_json(
    py: Python<'_>,
    scene: PathBuf,
    mask_name: Option<String>,
    mask_array: Option<PyReadonlyArray2<'_, u8>>,
    method: Option<String>,
    preset: Option<String>,
    alpha_deg: Option<f64>,
    r: Option<u32>,
    s: Option<u32>,
    m: Option<u32>,
    n: Option<u32>,
    scorer: &str,
    mask_polarity: Option<String>,
) -> PyResult<String> {
    let scorer = ScorerChoice::parse(scorer).ok_or_else(|| {
        InputError::new_err((
            format!("scorer: unknown scorer {scorer:?} (cpu, gpu, auto)"),
            "arguments",
            "scorer",
            "unknown scorer",
        ))
    })?;
    let polarity = match mask_polarity.as_deref() {
        None => PolarityChoice::Scene,
        Some(p) => PolarityChoice::parse(p).ok_or_else(|| {
            InputError::new_err((format!("mask_polarity: unknown {p:?}"), "arguments", "mask_polarity", "unknown"))
        })?,
    };
    let gray = mask_array.as_ref().map(gray_from_array).transpose()?;
    let method = match method.as_deref() {
        None => None,
        Some(name) => Some(Method::parse(name).ok_or_else(|| {
            InputError::new_err((
                format!("method: unknown method {name:?} ({})", METHOD_NAMES.join(", ")),
                "arguments",
                "method",
                "unknown method",
            ))
        })?),
    };
    let request = EstimateRequest { method, preset, alpha_deg, r, s, m, n, scorer, polarity };
    run_cancellable(py, move |cancel| {
        let scene = umbra::pipeline::load_scene(&scene)?;
        let options = PrepareOptions { polarity: request.polarity };
        let mut prepared = match gray {
            Some(g) => pipeline::prepare_from_gray(scene, "<array>", g, &options)?,
            None => pipeline::prepare_with(scene, mask_name.as_deref(), &options)?,
        };
        let result = pipeline::estimate_result(&mut prepared, &request, cancel)?;
        serde_json::to_string(&result).map_err(|e| umbra::Error::input("result", "json", e.to_string()))
    })
}

/// The scene as the library resolved it (pose included), as JSON text.
#[pyfunction]
fn scene_json(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    run_cancellable(py, move |_| {
        let scene = umbra::pipeline::load_scene(&path)?;
        let c = &scene.camera;
        let rows = |m: glam::DMat3| umbra::base::mat3_rows(m);
        let value = serde_json::json!({
            "path": scene.path.display().to_string(),
            "camera": {
                "K": rows(c.k), "R": rows(c.r), "t": c.t.to_array(),
                "image_size": [c.width, c.height],
            },
            "marker": { "size": scene.marker.size, "family": scene.marker.family, "id": scene.marker.id },
            "object": {
                "vertices": scene.mesh.vertices.len(),
                "triangles": scene.mesh.triangles.len(),
                "points": scene.mesh.object_points().len(),
            },
            "mask": scene.inputs.mask.as_ref().map_or_else(|| umbra::scene::PHOTO_MASK.to_string(), |m| m.display().to_string()),
            "masks": scene.inputs.masks.iter().map(|(n, p)| (n.clone(), p.display().to_string())).collect::<std::collections::BTreeMap<_, _>>(),
            "truth": scene.truth.map(|t| serde_json::json!({"light": t.light.to_array(), "kind": t.kind.as_str()})),
            "pose": umbra::report::result::PoseInfo::of(&scene),
        });
        Ok(value.to_string())
    })
}

/// `umbra pose --json` of a scene, as JSON text.
#[pyfunction]
fn pose_json(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    run_cancellable(py, move |_| {
        let scene = umbra::pipeline::load_scene(&path)?;
        let file = pipeline::pose_file(&scene)?;
        serde_json::to_string(&file).map_err(|e| umbra::Error::input("pose", "json", e.to_string()))
    })
}

/// The visible shadow S(v) of `light` (marker frame, toward the light) in the scene camera's
/// pixels: (bytes of 0/1, row-major, width, height).
#[pyfunction]
fn visible_shadow(py: Python<'_>, path: PathBuf, light: [f64; 3]) -> PyResult<(Vec<u8>, u32, u32)> {
    run_cancellable(py, move |_| {
        let scene = umbra::pipeline::load_scene(&path)?;
        let v = glam::DVec3::from_array(light);
        if !(v.is_finite() && v.length() > 0.0) {
            return Err(umbra::Error::input("arguments", "light", "must be a finite, non-zero vector"));
        }
        let c = scene.camera;
        let empty = vec![false; c.width as usize * c.height as usize];
        let scorer = umbra::shadow::CpuScorer::new(&c, &scene.mesh, &empty);
        let shadow = scorer.visible_shadow(v.normalize());
        Ok((shadow.into_iter().map(u8::from).collect(), c.width, c.height))
    })
}

#[pymodule]
fn _umbra(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add_function(wrap_pyfunction!(estimate_json, m)?)?;
    m.add_function(wrap_pyfunction!(scene_json, m)?)?;
    m.add_function(wrap_pyfunction!(pose_json, m)?)?;
    m.add_function(wrap_pyfunction!(visible_shadow, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
