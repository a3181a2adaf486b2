//! `umbra calibrate --fit SETS --check SETS --out DIR`: refits the calibrated bound's constants
//! (`uncertainty.radius50_deg` … `radius95_deg`). Scene sets are evaluated first (every mask
//! kind, both methods, resumable, under `DIR/eval/`); folders of eval results are read as they
//! are. The model is fitted on `--fit` and checked on `--check` (coverage and sharpness per mask
//! kind and per set), and written to `DIR/bound_model.json`: copy it over
//! `assets/bound_model.json` and rebuild to ship it.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::{Args, Parser};

use umbra::base::write_atomic;
use umbra::experiments::calibrate::{self, Sample};
use umbra::experiments::coverage;
use umbra::search::bound::{BoundModel, MethodModel};
use umbra::search::Method;
use umbra::Error;

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// What to fit on, comma-separated: scene sets (evaluated first) or folders of eval results.
    #[arg(long, value_delimiter = ',', required = true)]
    pub fit: Vec<PathBuf>,
    /// What to check the fit on (scenes it was not fitted on), as --fit.
    #[arg(long, value_delimiter = ',', required = true)]
    pub check: Vec<PathBuf>,
    /// Output folder: eval/ (the evaluations of scene sets), bound_model.json, calibration.md,
    /// calibration.json and reliability_METHOD.png.
    #[arg(long)]
    pub out: PathBuf,
    /// The methods to fit, comma-separated: "umbra", "thesis" or both (a method without rows
    /// keeps the bundled constants).
    // The values' own descriptions (umbra::search::Method) call umbra alone "the default", which
    // it is not here: they stay out of this help, the text above names the values.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "umbra,thesis", hide_possible_values = true)]
    pub method: Vec<Method>,
}

/// `umbra eval` as calibrate runs it on a scene set.
#[derive(Debug, Parser)]
struct EvalCommand {
    #[command(flatten)]
    eval: super::eval::EvalArgs,
}

fn is_scene_set(dir: &Path) -> bool {
    dir.join("set.json").is_file()
        || std::fs::read_dir(dir)
            .map(|entries| entries.filter_map(|e| e.ok()).any(|e| e.path().join("scene.toml").is_file()))
            .unwrap_or(false)
}

/// The folders whose rows to read for `dirs`: scene sets are evaluated under `out/eval/NAME/METHOD`.
fn result_folders(dirs: &[PathBuf], methods: &[Method], out: &Path) -> Result<Vec<PathBuf>> {
    let mut folders = Vec::new();
    for dir in dirs {
        if !dir.is_dir() {
            return Err(Error::input(dir, "--fit/--check", "is not a folder (a scene set or eval results)").into());
        }
        if !is_scene_set(dir) {
            folders.push(dir.clone());
            continue;
        }
        let name = dir.file_name().map_or("set".into(), |n| n.to_string_lossy().to_string());
        for method in methods {
            let target = out.join("eval").join(&name).join(method.name());
            println!("evaluate     {} with {} → {}", dir.display(), method.name(), target.display());
            let argv = [
                "eval".into(),
                dir.display().to_string(),
                "--out".into(),
                target.display().to_string(),
                // Every mask the scenes list, and the masks extracted from their photos (masks
                // that differ from the exact shadow as another renderer's would).
                "--masks".into(),
                "all,photo".into(),
                "--no-pictures".into(),
                "--method".into(),
                method.name().into(),
            ];
            let command = EvalCommand::try_parse_from(argv).map_err(|e| anyhow::anyhow!("{e}"))?;
            super::eval::run(command.eval)?;
            folders.push(target);
        }
    }
    Ok(folders)
}

fn samples_of(folders: &[PathBuf]) -> Result<Vec<Sample>> {
    let mut all = Vec::new();
    for f in folders {
        all.extend(calibrate::collect(f)?);
    }
    Ok(all)
}

pub fn run(args: CalibrateArgs) -> Result<()> {
    super::check_output_dir(&args.out, "--out")?;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::input(&args.out, "--out", format!("cannot create: {e}")))?;
    let fit_folders = result_folders(&args.fit, &args.method, &args.out)?;
    let check_folders = result_folders(&args.check, &args.method, &args.out)?;
    let fit_samples = samples_of(&fit_folders)?;
    let check_samples = samples_of(&check_folders)?;

    let bundled = BoundModel::bundled().clone();
    let mut model = bundled.clone();
    let mut md = String::from("# umbra calibrate: the calibrated bound\n\n");
    md += &format!(
        "Fitted on {} ({} estimates with a truth), checked on {} ({} estimates). Coverage is the share of \
         estimates whose true light lies within each radius; sharp means median radius90 ≤ 4 × median \
         error + 0.05°.\n\n",
        list(&args.fit),
        fit_samples.len(),
        list(&args.check),
        check_samples.len()
    );
    let mut reports = serde_json::Map::new();
    for method in &args.method {
        let name = method.name();
        let fit_on: Vec<&Sample> = fit_samples.iter().filter(|s| s.method == name).collect();
        let check_on: Vec<&Sample> = check_samples.iter().filter(|s| s.method == name).collect();
        // The thesis's answers are bounded with umbra's table, measured at the continuous optimum
        // next to them, plus their offset from it (`search::bound`): its rows are checked only.
        let (fitted, intro): (MethodModel, String) = match method {
            Method::Thesis => (
                model.umbra.clone(),
                "Bounded with umbra's table at the continuous optimum next to each answer, plus the answer's offset \
                 from it: nothing is fitted, the rows are checked."
                    .to_string(),
            ),
            Method::Umbra => {
                if fit_on.is_empty() {
                    md += &format!("## {name}\n\nNo rows to fit on: the bundled table is kept.\n\n");
                    continue;
                }
                let (fitted, left_out): (MethodModel, usize) = calibrate::fit(&fit_on)?;
                let intro = format!(
                    "{} estimates in the table; {left_out} left out because their mask shows no fault (another light's \
                     shadow matches it within 1 % of its pixels while the light is over 1° off).",
                    fitted.points.len()
                );
                (fitted, intro)
            }
        };
        let report = calibrate::check(&fitted, &check_on);
        let on_fit = calibrate::check(&fitted, &fit_on);
        md += &format!("## {name}\n\n{intro}\n\nChecked on the --check rows, per mask kind:\n\n");
        md += &calibrate::markdown_table("mask kind", &report.per_kind, report.overall.as_ref());
        md += "\nPer set:\n\n";
        md += &calibrate::markdown_table("set", &report.per_source, report.overall.as_ref());
        md += "\nOn the rows it was fitted on, per mask kind:\n\n";
        md += &calibrate::markdown_table("mask kind", &on_fit.per_kind, on_fit.overall.as_ref());
        md += "\n";
        if let Some(c) = &report.overall {
            println!(
                "{name:<12} check: 90 % holds {:.1} % of {} (50 / 68 / 95 %: {:.1} / {:.1} / {:.1} %), median radius90 {:.3}° vs error {:.3}°",
                100.0 * c.coverage90,
                c.scenes,
                100.0 * c.observed[0],
                100.0 * c.observed[1],
                100.0 * c.observed[3],
                c.median_radius90_deg,
                c.median_angle_deg
            );
        }
        let series: Vec<(String, coverage::Coverage)> =
            report.per_kind.iter().map(|(k, c)| (k.clone(), c.clone())).collect();
        let png = coverage::reliability_png(&format!("{name}: calibrated bound on the check rows"), &series)?;
        write_atomic(&args.out.join(format!("reliability_{name}.png")), &png)?;
        reports.insert(name.to_string(), serde_json::to_value(&report)?);
        if *method == Method::Umbra {
            model.umbra = fitted;
        }
    }
    model.fitted_on = format!("umbra calibrate --fit {} --check {}", list(&args.fit), list(&args.check));
    // Compact, one calibration point a line: small to ship, and a refit's diff reads by point.
    let text = serde_json::to_string(&model)?.replace("],[", "],\n[");
    write_atomic(&args.out.join("bound_model.json"), format!("{text}\n").as_bytes())?;
    write_atomic(&args.out.join("calibration.md"), md.as_bytes())?;
    write_atomic(&args.out.join("calibration.json"), serde_json::to_string_pretty(&reports)?.as_bytes())?;
    println!("report       {}", args.out.join("calibration.md").display());
    println!(
        "model        {} (to ship it: copy it over assets/bound_model.json and rebuild)",
        args.out.join("bound_model.json").display()
    );
    Ok(())
}

fn list(paths: &[PathBuf]) -> String {
    paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(",")
}
