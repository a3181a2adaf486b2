//! The app's panels, one file each: the menu and status strip, the search parameters and run
//! controls, the result and exports, the annotation, the pose, the cap view, the viewport and
//! the dialogs. Each panel reads and changes the `UmbraApp` state; none of them computes
//! anything the library does not. Helpers two panels share live here.

mod annotation;
mod cap;
mod dialogs;
mod menu;
mod pose;
mod result;
mod search;
mod stream;
mod viewport;

use std::path::PathBuf;

use egui::{Color32, Ui};
use glam::DVec3;

pub use annotation::annotation_panel;
pub use cap::cap_panel;
pub use dialogs::dialogs;
pub use menu::{menu_bar, status_bar};
pub use pose::pose_panel;
pub use result::{export_all, export_light, export_result, result_panel};
pub use search::search_panel;
pub use stream::{stream_panel, stream_viewport};
pub use viewport::viewport_panel;

/// How long an information notice stays in the status strip (errors stay until dismissed).
pub const NOTICE_LIFETIME: std::time::Duration = std::time::Duration::from_secs(8);

pub(super) const TRUTH_COLOR: Color32 = Color32::from_rgb(255, 80, 200);
pub(super) const RESULT_COLOR: Color32 = Color32::from_rgb(120, 230, 255);
pub(super) const INITIAL_COLOR: Color32 = Color32::from_rgb(200, 200, 200);

pub(super) fn save_dialog(name: &str, ext: &str) -> Option<PathBuf> {
    rfd::FileDialog::new().set_file_name(name).add_filter(ext, &[ext]).save_file()
}

pub(super) fn pick(filter: &str, exts: &[&str]) -> Option<PathBuf> {
    rfd::FileDialog::new().add_filter(filter, exts).pick_file()
}

/// A labelled number field that kittest and screen readers find by its label.
pub(super) fn number<T: egui::emath::Numeric>(
    ui: &mut Ui,
    label: &str,
    value: &mut T,
    range: std::ops::RangeInclusive<T>,
    speed: f64,
) -> bool {
    ui.horizontal(|ui| {
        let l = ui.label(label);
        ui.add(egui::DragValue::new(value).range(range).speed(speed)).labelled_by(l.id).changed()
    })
    .inner
}

pub(super) fn fmt_vec(v: DVec3) -> String {
    format!("[{:.6}, {:.6}, {:.6}]", v.x, v.y, v.z)
}
