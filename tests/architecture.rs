//! The data flows down: each stage of `src/` imports only the stages below it
//! (docs/architecture.md). This reads the sources and fails on an import that goes up or
//! sideways, so a knot cannot come back unnoticed. Test code (`#[cfg(test)]` modules, `tests.rs`
//! files) may use any stage: it exercises the stage together with the ones that load its inputs.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The stages of the library, lowest first; a stage may import the stages of a lower rank only.
const RANKS: &[(&str, u32)] = &[
    ("error", 0),
    ("warning", 1),
    ("base", 1),
    ("scene", 2),
    ("mask", 2),
    ("shadow", 3),
    ("pose", 3),
    ("render", 3),
    ("annotate", 3),
    ("search", 4),
    ("report", 5),
    ("pipeline", 6),
    ("synth", 7),
    ("experiments", 7),
    ("live", 7),
    ("bench", 8),
    ("app", 8),
];

fn rank(module: &str) -> Option<u32> {
    RANKS.iter().find(|(m, _)| *m == module).map(|(_, r)| *r)
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file of a module (a file `src/m.rs` or a folder `src/m/`), test files left out.
fn module_files(module: &str) -> Vec<PathBuf> {
    let file = src().join(format!("{module}.rs"));
    if file.is_file() {
        return vec![file];
    }
    let mut files = Vec::new();
    let mut folders = vec![src().join(module)];
    while let Some(dir) = folders.pop() {
        for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let path = entry.expect("entry").path();
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
            if path.is_dir() {
                folders.push(path);
            } else if name.ends_with(".rs") && name != "tests.rs" && !name.ends_with("_tests.rs") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

/// The stages a source file imports (`crate::NAME`), outside comments and test modules.
fn imports(text: &str) -> BTreeSet<String> {
    let code = text.split("#[cfg(test)]").next().unwrap_or_default();
    let mut found = BTreeSet::new();
    for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
        let mut rest = line;
        while let Some(at) = rest.find("crate::") {
            rest = &rest[at + "crate::".len()..];
            let names: Vec<&str> = match rest.strip_prefix('{') {
                // `use crate::{mask, scene::Scene};`
                Some(group) => group.split('}').next().unwrap_or_default().split(',').collect(),
                None => vec![rest],
            };
            for name in names {
                let name: String = name.trim().chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
                found.insert(name);
            }
        }
    }
    found
}

#[test]
fn every_stage_imports_only_the_stages_below_it() {
    let mut upward = Vec::new();
    for (module, own) in RANKS {
        let files = module_files(module);
        assert!(!files.is_empty(), "no sources for the stage {module}");
        for file in files {
            let text = std::fs::read_to_string(&file).expect("read source");
            for dep in imports(&text) {
                // Re-exports at the crate root (`crate::Result`, `crate::Error`) are the error stage.
                let dep = if dep.is_empty() || dep.starts_with(char::is_uppercase) { "error".to_string() } else { dep };
                if dep == *module {
                    continue;
                }
                match rank(&dep) {
                    Some(r) if r < *own => {}
                    Some(r) => upward.push(format!(
                        "{} ({module}, rank {own}) imports {dep} (rank {r})",
                        file.strip_prefix(src()).unwrap().display()
                    )),
                    None => upward.push(format!("{} imports crate::{dep}, a stage not in RANKS", file.display())),
                }
            }
        }
    }
    assert!(upward.is_empty(), "imports against the flow:\n{}", upward.join("\n"));
}

#[test]
fn every_module_of_the_library_has_a_rank() {
    let lib = std::fs::read_to_string(src().join("lib.rs")).expect("lib.rs");
    let modules: Vec<&str> =
        lib.lines().filter_map(|l| l.trim().strip_prefix("pub mod ")).map(|m| m.trim_end_matches(';')).collect();
    assert!(modules.len() >= 10, "lib.rs lists {modules:?}");
    for m in &modules {
        assert!(rank(m).is_some(), "src/lib.rs declares `{m}`, which RANKS does not place");
    }
    // The check above sees something: a known upward import would be caught.
    let seen = imports("use crate::pipeline::load_scene;\nuse crate::{mask, scene::Scene};\n// crate::app\n");
    assert_eq!(seen, BTreeSet::from(["mask".to_string(), "pipeline".to_string(), "scene".to_string()]));
}
