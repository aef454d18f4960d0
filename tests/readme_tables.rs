//! The README's section-3 tables are the reproduction's generated
//! `docs/reproduction/tables.md` (written by `rbcflow reproduce`), copied
//! unchanged: not written by hand.

fn read(rel: &str) -> String {
    let path = format!("{}/{rel}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn readme_section_3_tables_are_the_reproductions() {
    let readme = read("README.md");
    let tables = read("docs/reproduction/tables.md");
    let (body, verdicts) = tables
        .split_once("\nVerdicts:")
        .expect("tables.md ends with its verdict count");
    let groups: Vec<String> = body
        .split("\n### ")
        .skip(1)
        .map(|g| format!("### {}", g.trim_end()))
        .collect();
    assert!(groups.len() >= 3, "{} groups in tables.md", groups.len());
    for g in &groups {
        let title = g.lines().next().unwrap_or_default();
        assert!(g.lines().count() > 4, "{title}: no table");
        assert!(
            readme.contains(g.as_str()),
            "README.md lacks the generated group `{title}` exactly as in docs/reproduction/tables.md"
        );
    }
    let count = verdicts.split(';').next().unwrap_or_default().trim();
    assert!(
        readme.contains(count),
        "README.md lacks the verdict count `{count}`"
    );
}
