//! The scene file as written: serde structs that mirror `scene.toml` (docs/formats.md)
//! key for key, before any validation.
//!
//! Every field is optional here and every table denies unknown keys. Optional, because a missing
//! field is reported by the validation in `scene` with its full TOML path ("object.radius"),
//! which serde's own "missing field" message cannot do; denying unknown keys, because a typo
//! ("alpha = 30" for "alpha_deg = 30") must not silently fall back to a default.

use std::collections::BTreeMap;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde::Deserialize;

use crate::error::{Error, Result};

/// The whole file: one optional table per section.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneTable {
    pub camera: Option<CameraTable>,
    pub marker: Option<MarkerTable>,
    pub object: Option<ObjectTable>,
    pub inputs: Option<InputsTable>,
    pub truth: Option<TruthTable>,
    pub search: Option<SearchSection>,
}

/// `[camera]`: intrinsics (K, fov_y_deg or a calibration file) and the pose R, t.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraTable {
    /// Width and height of the image that K refers to.
    pub image_size: Option<[i64; 2]>,
    /// Intrinsics, row by row.
    #[serde(rename = "K")]
    pub k: Option<[[f64; 3]; 3]>,
    /// Vertical field of view, instead of K.
    pub fov_y_deg: Option<f64>,
    /// An OpenCV calibration file, instead of K (not supported yet).
    pub calibration: Option<String>,
    /// Rotation marker → camera, row by row.
    #[serde(rename = "R")]
    pub r: Option<[[f64; 3]; 3]>,
    /// Translation marker → camera.
    pub t: Option<[f64; 3]>,
    /// Lens distortion [k1, k2, p1, p2, k3].
    pub distortion: Option<Vec<f64>>,
    /// How the frames' values relate to light: "srgb" (the default) or "linear".
    pub transfer: Option<crate::base::images::Transfer>,
}

/// `[marker]`: the fiducial the object stands on.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerTable {
    pub size: Option<LengthField>,
    pub family: Option<String>,
    pub id: Option<u32>,
    pub corners: Option<Vec<[f64; 2]>>,
    /// Whose tag image was printed: "apriltag" (the official images, the default) or "opencv"
    /// (OpenCV's, turned by 180°).
    pub orientation: Option<String>,
    /// `family = "artoolkit"`: "hiro", "kanji" or a `.patt` file.
    pub pattern: Option<String>,
    /// `family = "artoolkit"`: the pattern's share of the black square's side (0.5).
    pub pattern_ratio: Option<f64>,
}

/// A length in a scene file: a number, in metres, or a string with its unit (`"5.3cm"`,
/// `"53mm"`, `"0.053m"`, `"2in"`). Converted by `metres` during validation, so that a bad unit
/// is reported with the key it was under.
#[derive(Debug, Clone, PartialEq)]
pub enum LengthField {
    Metres(f64),
    Text(String),
}

/// By hand rather than `#[serde(untagged)]`, whose error for a wrong type ("data did not match
/// any variant") does not say what a length looks like.
impl<'de> Deserialize<'de> for LengthField {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = LengthField;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a length: a number in metres, or a string with its unit such as \"5.3cm\" or \"53mm\"")
            }
            fn visit_f64<E>(self, v: f64) -> std::result::Result<LengthField, E> {
                Ok(LengthField::Metres(v))
            }
            fn visit_i64<E>(self, v: i64) -> std::result::Result<LengthField, E> {
                Ok(LengthField::Metres(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> std::result::Result<LengthField, E> {
                Ok(LengthField::Metres(v as f64))
            }
            fn visit_str<E>(self, v: &str) -> std::result::Result<LengthField, E> {
                Ok(LengthField::Text(v.to_string()))
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

impl LengthField {
    /// The length in metres; an error says what is wrong with the text.
    pub fn metres(&self) -> std::result::Result<f64, String> {
        match self {
            LengthField::Metres(v) => Ok(*v),
            LengthField::Text(t) => crate::base::units::parse_length_m(t),
        }
    }

    /// Whether the file gave the length as a bare number (no unit written).
    pub fn is_bare_number(&self) -> bool {
        matches!(self, LengthField::Metres(_))
    }
}

/// The kinds of object a scene can hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectKindField {
    Box,
    Cylinder,
    Sphere,
    Gltf,
}

/// `[object]`: the known virtual object standing on the marker.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectTable {
    pub kind: Option<ObjectKindField>,
    pub size: Option<[LengthField; 3]>,
    pub radius: Option<LengthField>,
    pub height: Option<LengthField>,
    pub path: Option<String>,
    pub position: Option<[LengthField; 2]>,
    pub yaw_deg: Option<f64>,
    /// How far the object's real size may differ from the declared one: one relative fraction
    /// for every axis, or three (the object's x, y, z).
    pub size_tolerance: Option<SizeToleranceField>,
}

/// `[object] size_tolerance`: `0.05` or `[0.02, 0.02, 0.1]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(untagged)]
pub enum SizeToleranceField {
    All(f64),
    PerAxis([f64; 3]),
}

/// Which mask value marks the shadow. Kept local to the scene file; the mask stage gets a plain
/// `is_black` flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MaskPolarityField {
    White,
    Black,
}

/// `[inputs]`: the images of the view.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputsTable {
    pub mask: Option<String>,
    /// Other masks of the same view, by name (BTreeMap: ordered by name).
    pub masks: Option<BTreeMap<String, String>>,
    pub mask_region: Option<[f64; 4]>,
    pub mask_polarity: Option<MaskPolarityField>,
    pub frame: Option<String>,
    pub frame_with_object: Option<String>,
    /// Named photo variants (`[inputs.photos.NAME]`, `--mask photo:NAME`), ordered by name.
    pub photos: Option<BTreeMap<String, PhotoTable>>,
}

/// `[inputs.photos.NAME]`: another photo of the view to extract the shadow mask from (a
/// nuisance of a synthetic set, a second exposure): the photo with the object and, for the pair
/// route, the reference without it.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhotoTable {
    pub frame_with_object: Option<String>,
    /// Absent: the photo alone (the single route).
    pub frame: Option<String>,
    /// How these photos' values relate to light; absent: `[camera] transfer`.
    pub transfer: Option<crate::base::images::Transfer>,
}

/// How the true light of a scene is known.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TruthKindField {
    Gt,
    Egt,
}

/// `[truth]`: the light the estimate is compared with.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthTable {
    pub light: Option<[f64; 3]>,
    pub kind: Option<TruthKindField>,
    /// The light's 90 % uncertainty radius, degrees, when the truth was estimated with one
    /// (`umbra egt --edge`).
    pub radius90_deg: Option<f64>,
}

/// `[search]`: parameters of the search; what is missing takes the defaults (docs/formats.md).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchSection {
    pub method: Option<String>,
    pub alpha_deg: Option<f64>,
    pub r: Option<u32>,
    pub s: Option<u32>,
    pub m: Option<u32>,
    pub n: Option<u32>,
}

/// Parses the text of a scene file. `file` is only used in error messages.
///
/// Two steps, so that every error names its field: first the TOML syntax (toml's message with
/// line and column, field "toml"), then the types. serde's errors on a parsed value do not say
/// where they happened, so when the typed pass fails each key is tried on its own to find the
/// one at fault.
pub fn parse(text: &str, file: &Path) -> Result<SceneTable> {
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let at = e.span().map(|s| line_column(text, s.start)).map(|(l, c)| format!("line {l}, column {c}: "));
        let message = e.message().trim_end().replace('\n', "; ");
        Error::input(file, "toml", format!("{}{message}", at.unwrap_or_default()))
    })?;
    match toml::Value::Table(table.clone()).try_into::<SceneTable>() {
        Ok(scene) => Ok(scene),
        Err(whole) => Err(locate_error(&table, file)
            .unwrap_or_else(|| Error::input(file, "toml", whole.message().trim_end().to_string()))),
    }
}

/// Finds the first key of `table` whose value does not deserialize, as an input error on
/// "section.key" (or "section" for an unknown section or a section that is not a table).
fn locate_error(table: &toml::Table, file: &Path) -> Option<Error> {
    for (section, value) in table {
        let found = match section.as_str() {
            "camera" => probe::<CameraTable>(section, value),
            "marker" => probe::<MarkerTable>(section, value),
            "object" => probe::<ObjectTable>(section, value),
            "inputs" => probe::<InputsTable>(section, value).map(|found| probe_photos(value).unwrap_or(found)),
            "truth" => probe::<TruthTable>(section, value),
            "search" => probe::<SearchSection>(section, value),
            _ => Some((
                section.clone(),
                format!("unknown section{} (known: {})", did_you_mean(section, SECTIONS), SECTIONS.join(", ")),
            )),
        };
        if let Some((field, message)) = found {
            return Some(Error::input(file, field, message));
        }
    }
    None
}

/// Deserializes a section one key at a time (all fields are optional, so a single key is a
/// valid table) and returns the path and message of the first key that fails.
fn probe<T: DeserializeOwned>(section: &str, value: &toml::Value) -> Option<(String, String)> {
    let Some(keys) = value.as_table() else {
        return Some((section.to_string(), format!("expected a table [{section}]")));
    };
    keys.iter().find_map(|(key, item)| {
        let mut one = toml::Table::new();
        one.insert(key.clone(), item.clone());
        toml::Value::Table(one)
            .try_into::<T>()
            .err()
            .map(|e| (format!("{section}.{key}"), suggest_known_key(key, e.message().trim_end())))
    })
}

/// The key at fault inside `[inputs.photos.NAME]` ("inputs.photos.NAME.key", or
/// "inputs.photos.NAME" for a variant that is not a table), which `probe` on `[inputs]` can only
/// call "inputs.photos".
fn probe_photos(inputs: &toml::Value) -> Option<(String, String)> {
    let photos = inputs.get("photos")?.as_table()?;
    photos.iter().find_map(|(name, variant)| probe::<PhotoTable>(&format!("inputs.photos.{name}"), variant))
}

/// The sections a scene file may have.
const SECTIONS: &[&str] = &["camera", "marker", "object", "inputs", "truth", "search"];

/// serde's "unknown field `x`, expected one of `a`, `b`" (or "expected `a`") with the nearest
/// known key appended: "…; did you mean `a`?". Other messages pass unchanged.
fn suggest_known_key(key: &str, message: &str) -> String {
    let Some(rest) = message.strip_prefix("unknown field `") else { return message.to_string() };
    let Some((_, expected)) = rest.split_once("expected") else { return message.to_string() };
    let known: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
    format!("{message}{}", did_you_mean(key, &known))
}

/// "; did you mean `k`?" for the known name nearest to `word` (edit distance, ignoring case;
/// ties to the first listed), or "" when there is none.
fn did_you_mean(word: &str, known: &[&str]) -> String {
    let word = word.to_lowercase();
    known
        .iter()
        .min_by_key(|k| edit_distance(&word, &k.to_lowercase()))
        .map_or(String::new(), |k| format!("; did you mean `{k}`?"))
}

/// Levenshtein distance in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let above = row[j + 1];
            row[j + 1] = (above + 1).min(row[j] + 1).min(diagonal + usize::from(ca != cb));
            diagonal = above;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod suggestion_tests {
    use super::*;

    #[test]
    fn edit_distance_counts_edits() {
        assert_eq!(edit_distance("alpha", "alpha_deg"), 4);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    #[test]
    fn unknown_keys_suggest_the_nearest_known_key() {
        let file = Path::new("scene.toml");
        for (text, field, suggestion) in [
            ("[search]\nalpha = 30\n", "search.alpha", "did you mean `alpha_deg`?"),
            ("[marker]\nsise = 1.0\n", "marker.sise", "did you mean `size`?"),
            ("[camera]\nk = 1\n", "camera.k", "did you mean `K`?"),
            ("[inputs]\nmask_polarty = \"black\"\n", "inputs.mask_polarty", "did you mean `mask_polarity`?"),
            ("[camra]\nx = 1\n", "camra", "did you mean `camera`?"),
        ] {
            match parse(text, file) {
                Err(Error::Input { field: f, message, .. }) => {
                    assert_eq!(f, field, "{text}");
                    assert!(message.contains(suggestion), "{text}: {message}");
                }
                other => panic!("{text}: expected an input error, got {other:?}"),
            }
        }
    }
}

/// One-based line and column (in characters) of byte offset `at` in `text`.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let at = at.min(text.len());
    let before = text.get(..at).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}
