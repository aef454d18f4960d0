//! The README's *Validation* table and the test suite name the same tests:
//! every test function of the crate (`src/**/*.rs`, `tests/**/*.rs`) is
//! named in the first column of a row, every name there is a test (a `*`
//! in a name matches any run of characters), and every row names a test and
//! fills its four columns (test, checks, tolerance, measured).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

const HEADING: &str = "## Validation (all in `cargo test --release`)";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The name of every `fn` that follows a `#[test]` line, across attribute
/// lines (`#[ignore = ...]`, ...), comments and blank lines.
fn test_names_in(text: &str) -> Vec<String> {
    let mut names = Vec::new();
    let mut pending = false;
    for line in text.lines() {
        let s = line.trim();
        if s == "#[test]" {
            pending = true;
            continue;
        }
        if !pending || s.is_empty() || s.starts_with("#[") || s.starts_with("//") {
            continue;
        }
        pending = false;
        if let Some(at) = s.find("fn ") {
            let name: String = s[at + 3..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                names.push(name);
            }
        }
    }
    names
}

/// Every test function of the crate, as (name, file relative to the root).
fn all_tests() -> Vec<(String, String)> {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    rust_files(&root().join("tests"), &mut files);
    let mut tests = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let rel = f.strip_prefix(root()).unwrap().display().to_string();
        for n in test_names_in(&text) {
            tests.push((n, rel.clone()));
        }
    }
    tests
}

/// The cells of a table row, split at the `|`s that are neither escaped
/// (`\|`) nor inside a code span.
fn cells(row: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut code = false;
    let mut prev = ' ';
    for c in row.trim().chars() {
        match c {
            '`' => {
                code = !code;
                cur.push(c);
            }
            '|' if !code && prev != '\\' => {
                out.push(cur.trim().to_string());
                cur.clear();
            }
            _ => cur.push(c),
        }
        prev = c;
    }
    out.push(cur.trim().to_string());
    // The leading and trailing `|` leave an empty cell at each end.
    if out.first().is_some_and(|c| c.is_empty()) {
        out.remove(0);
    }
    if out.last().is_some_and(|c| c.is_empty()) {
        out.pop();
    }
    out
}

/// The rows of the README's Validation table (header and rule left out).
fn table_rows() -> Vec<String> {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = readme
        .find(HEADING)
        .unwrap_or_else(|| panic!("README.md has no heading {HEADING:?}"));
    let section = &readme[start + HEADING.len()..];
    let section = &section[..section.find("\n## ").unwrap_or(section.len())];
    let lines: Vec<&str> = section
        .lines()
        .filter(|l| l.trim_start().starts_with('|'))
        .collect();
    assert!(
        lines.len() > 2 && cells(lines[0])[0] == "test" && lines[1].starts_with("|---"),
        "the Validation table's header is not `| test | checks | tolerance | measured |`"
    );
    lines[2..].iter().map(|l| l.to_string()).collect()
}

/// The backticked test names (or globs) of a first cell; backticked paths
/// such as `tests/vtk.rs` are not names.
fn names_in_cell(cell: &str) -> Vec<String> {
    cell.split('`')
        .skip(1)
        .step_by(2)
        .filter(|s| {
            !s.is_empty()
                && s.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '*')
        })
        .map(str::to_string)
        .collect()
}

/// `*` matches any run of characters (none included); the rest literally.
fn glob_match(pattern: &str, name: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return pattern == name;
    }
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if !name.starts_with(first) || name.len() < first.len() + last.len() {
        return false;
    }
    let mut rest = &name[first.len()..];
    for mid in &parts[1..parts.len() - 1] {
        match rest.find(mid) {
            Some(at) => rest = &rest[at + mid.len()..],
            None => return false,
        }
    }
    rest.len() >= last.len() && rest.ends_with(last)
}

#[test]
fn glob_and_cell_helpers_work() {
    assert!(glob_match("*_cell_is_carried", "explicit_cell_is_carried"));
    assert!(glob_match("a*c*e", "abcde") && glob_match("a*", "a") && glob_match("ab", "ab"));
    assert!(!glob_match("a*c", "ab") && !glob_match("ab*ba", "aba") && !glob_match("ab", "abc"));
    assert_eq!(
        cells("| `a`, `b` | `x|y` and \\| z | 1e-3 | 2e-4 |"),
        ["`a`, `b`", "`x|y` and \\| z", "1e-3", "2e-4"]
    );
    assert_eq!(names_in_cell("`a_b`, `c*` (`tests/x.rs`)"), ["a_b", "c*"]);
    let sample = "#[test]\n#[ignore = \"slow\"]\n// note\n\nfn slow_one() {}\n#[test]\nfn fast_one() {}\nfn helper() {}\n";
    assert_eq!(test_names_in(sample), ["slow_one", "fast_one"]);
}

#[test]
fn every_test_is_in_the_validation_table_and_every_row_is_a_test() {
    let tests = all_tests();
    let rows = table_rows();
    // Not vacuous: the crate has about 250 tests and the table about 100 rows.
    assert!(tests.len() > 100, "only {} tests found", tests.len());
    assert!(rows.len() > 50, "only {} table rows found", rows.len());

    let mut bad_rows = Vec::new();
    let mut patterns = Vec::new();
    for row in &rows {
        let c = cells(row);
        let names = names_in_cell(&c[0]);
        if c.len() != 4 || c.iter().any(|x| x.is_empty()) || names.is_empty() {
            bad_rows.push(row.clone());
        }
        patterns.extend(names);
    }

    let unknown: BTreeSet<&String> = patterns
        .iter()
        .filter(|p| !tests.iter().any(|(t, _)| glob_match(p, t)))
        .collect();
    let missing: BTreeSet<String> = tests
        .iter()
        .filter(|(t, _)| !patterns.iter().any(|p| glob_match(p, t)))
        .map(|(t, f)| format!("{t} ({f})"))
        .collect();

    let mut msg = String::new();
    if !missing.is_empty() {
        msg += &format!(
            "\n{} tests are not in the README's Validation table:\n  {}",
            missing.len(),
            missing.into_iter().collect::<Vec<_>>().join("\n  ")
        );
    }
    if !unknown.is_empty() {
        msg += &format!(
            "\n{} names in the Validation table match no test:\n  {}",
            unknown.len(),
            unknown
                .into_iter()
                .cloned()
                .collect::<Vec<_>>()
                .join("\n  ")
        );
    }
    if !bad_rows.is_empty() {
        msg += &format!(
            "\n{} rows lack four filled cells or a test name:\n  {}",
            bad_rows.len(),
            bad_rows.join("\n  ")
        );
    }
    assert!(msg.is_empty(), "{msg}");
    eprintln!("{} tests, {} table rows", tests.len(), rows.len());
}
