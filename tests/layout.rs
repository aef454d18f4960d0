//! The layering of the crate (README, *Layout*): each module uses only the
//! modules below it, `membrane/` and `rigid/` know nothing of the fluid or
//! the couplings, and there are no cycles inside a module folder. Read from
//! the source: every `crate::NAME` path in a module's non-test files must
//! name a module it may use.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Each module and what it may use (besides itself).
const ALLOWED: &[(&str, &[&str])] = &[
    ("grid", &[]),
    ("linalg", &[]),
    ("config", &[]),
    ("fluid", &["grid", "linalg", "config"]),
    ("ib", &["grid", "config"]),
    ("membrane", &["grid", "linalg", "config", "ib"]),
    ("rigid", &["grid", "linalg", "config"]),
    (
        "coupling",
        &[
            "grid", "linalg", "config", "fluid", "ib", "membrane", "rigid",
        ],
    ),
    ("diagnostics", &["grid", "config", "membrane", "rigid"]),
    (
        "setup",
        &[
            "grid", "linalg", "config", "fluid", "ib", "membrane", "rigid", "coupling",
        ],
    ),
    ("io", &["config", "diagnostics"]),
    ("presets", &["config"]),
    (
        "simulation",
        &[
            "grid",
            "linalg",
            "config",
            "fluid",
            "ib",
            "membrane",
            "rigid",
            "coupling",
            "diagnostics",
            "setup",
            "io",
        ],
    ),
    (
        "rest_ib",
        &[
            "grid",
            "config",
            "fluid",
            "ib",
            "membrane",
            "coupling",
            "setup",
            "simulation",
            "presets",
        ],
    ),
    (
        "reproduce",
        &["config", "diagnostics", "io", "presets", "rigid", "setup"],
    ),
    (
        "sweep",
        &[
            "config",
            "membrane",
            "coupling",
            "setup",
            "simulation",
            "io",
            "presets",
        ],
    ),
];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The non-test `.rs` files of a module (a folder, a file, or a file with
/// its submodules in the folder of its name).
fn files(module: &str) -> Vec<PathBuf> {
    let dir = src().join(module);
    let file = src().join(format!("{module}.rs"));
    if dir.is_dir() {
        let mut out: Vec<PathBuf> = file.is_file().then_some(file).into_iter().collect();
        let mut stack = vec![dir];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else if p.extension().is_some_and(|x| x == "rs") {
                    out.push(p);
                }
            }
        }
        out.retain(|p| !is_test_file(p));
        out.sort();
        out
    } else {
        vec![file]
    }
}

fn is_test_file(p: &Path) -> bool {
    let name = p.file_name().unwrap().to_string_lossy();
    name.ends_with("_tests.rs") || name == "tests.rs"
}

/// The text of a file up to its `#[cfg(test)]` module (tests may use test helpers).
fn code(p: &Path) -> String {
    let text = std::fs::read_to_string(p).unwrap();
    match text.find("#[cfg(test)]") {
        Some(i) => text[..i].to_string(),
        None => text,
    }
}

/// Every `crate::NAME` in `text`.
fn crate_uses(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (i, _) in text.match_indices("crate::") {
        if i > 0 && text.as_bytes()[i - 1] == b'$' {
            continue; // `$crate::` in a macro
        }
        let rest = &text[i + "crate::".len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if !name.is_empty() {
            out.insert(name);
        }
    }
    out
}

#[test]
fn modules_import_only_downwards() {
    let mut bad = vec![];
    for (module, allowed) in ALLOWED {
        for f in files(module) {
            for used in crate_uses(&code(&f)) {
                if used != *module && !allowed.contains(&used.as_str()) {
                    bad.push(format!("{} uses crate::{used}", f.display()));
                }
            }
        }
    }
    assert!(
        bad.is_empty(),
        "upward or sideways imports:\n{}",
        bad.join("\n")
    );
}

#[test]
fn mechanics_know_nothing_of_the_fluid() {
    for module in ["membrane", "rigid"] {
        for f in files(module) {
            let c = code(&f);
            for forbidden in ["crate::fluid", "crate::coupling"] {
                assert!(
                    !c.contains(forbidden),
                    "{} mentions {forbidden}",
                    f.display()
                );
            }
        }
    }
}

/// Inside `rigid/`, `shape` is below `particle`: no cycle.
#[test]
fn no_cycle_in_rigid() {
    let shape = code(&src().join("rigid/shape.rs"));
    assert!(!shape.contains("particle::") && !shape.contains("super::particle"));
}

/// The removed experimental coupling (a carried multiplier, `Coupling::Multiplier`,
/// `coupling = "multiplier"`) leaves no trace in the source. (The word itself
/// may return: the exact rigid constraint solves for Lagrange multipliers.)
#[test]
fn no_multiplier_coupling_left() {
    for (module, _) in ALLOWED.iter().chain([("cli", &[][..])].iter()) {
        for f in files(module) {
            let text = std::fs::read_to_string(&f).unwrap();
            for trace in [
                "Multiplier",
                "\"multiplier\"",
                "set_memory",
                "rebuild_transported",
            ] {
                assert!(!text.contains(trace), "{} has {trace}", f.display());
            }
        }
    }
}

/// The layering test itself can fail: a sample with an upward import is caught.
#[test]
fn the_import_scan_sees_paths() {
    let uses = crate_uses("use crate::fluid::{A, B};\nlet x = crate::coupling::f(); $crate::m!()");
    assert!(uses.contains("fluid") && uses.contains("coupling") && !uses.contains("m"));
}
