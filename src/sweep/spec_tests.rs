use super::*;
use crate::sweep::check_point;

const SPEC: &str = r#"
[sweep]
name = "t"
base = "rbc-center-s0.481-kb1"
set = ["time.end_ms=0.1"]
[axes]
"cell.0.swelling_ratio" = { from = 0.45, to = 0.95, step = 0.05 }
"cell.0.bending_multiple" = [0.1, 1, 10, 100]
"#;

#[test]
fn cross_counts_and_keeps_file_order() {
    let s = SweepSpec::parse(SPEC).unwrap();
    assert_eq!(s.axes[0].key, "cell.0.swelling_ratio");
    assert_eq!(s.axes[1].key, "cell.0.bending_multiple");
    assert_eq!(s.count().unwrap(), 44);
    let p = s.points().unwrap();
    assert_eq!(p.len(), 44);
    // The first axis varies slowest.
    assert_eq!(p[0].name, "swelling_ratio=0.45,bending_multiple=0.1");
    assert_eq!(p[1].name, "swelling_ratio=0.45,bending_multiple=1");
    assert_eq!(p[4].name, "swelling_ratio=0.5,bending_multiple=0.1");
    assert_eq!(p[43].name, "swelling_ratio=0.95,bending_multiple=100");
    assert_eq!(
        p[1].overrides(),
        ["cell.0.swelling_ratio=0.45", "cell.0.bending_multiple=1"]
    );
    assert_eq!(
        s.sets_of(&p[1]),
        [
            "time.end_ms=0.1",
            "cell.0.swelling_ratio=0.45",
            "cell.0.bending_multiple=1"
        ]
    );
}

#[test]
fn reversed_file_order_is_kept_too() {
    let text = r#"
[sweep]
name = "t"
base = "rbc-center-s0.481-kb1"
[axes]
"z.b" = [1, 2]
"a.c" = [3]
"#;
    let s = SweepSpec::parse(text).unwrap();
    let keys: Vec<&str> = s.axes.iter().map(|a| a.key.as_str()).collect();
    assert_eq!(keys, ["z.b", "a.c"]);
}

#[test]
fn step_ranges_are_inclusive_and_exact() {
    let s = SweepSpec::parse(SPEC).unwrap();
    let v: Vec<f64> = s.axes[0]
        .values
        .iter()
        .map(|v| v.as_float().unwrap())
        .collect();
    assert_eq!(v.len(), 11);
    assert_eq!(v[0], 0.45);
    assert_eq!(v[10], 0.95);
    assert_eq!(v[3], 0.6);
    assert_eq!(v[5], 0.7);
    for (i, x) in v.iter().enumerate() {
        assert_eq!(
            *x,
            format!("{:.2}", 0.45 + 0.05 * i as f64)
                .parse::<f64>()
                .unwrap()
        );
    }
    assert_eq!(
        step_range("k", 0.0, 1.0, 0.1).unwrap(),
        [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    );
    // An end that the steps miss is not passed.
    assert_eq!(step_range("k", 1.0, 2.5, 1.0).unwrap(), [1.0, 2.0]);
    assert!(step_range("k", 1.0, 0.0, 0.5).is_err());
    assert!(step_range("k", 1.0, 2.0, 0.0).is_err());
}

#[test]
fn count_ranges_linear_and_log() {
    assert_eq!(
        count_range("k", 0.0, 1.0, 5, None).unwrap(),
        [0.0, 0.25, 0.5, 0.75, 1.0]
    );
    assert_eq!(
        count_range("k", 0.1, 100.0, 4, Some("log")).unwrap(),
        [0.1, 1.0, 10.0, 100.0]
    );
    assert!(count_range("k", 0.0, 1.0, 3, Some("log")).is_err());
    assert!(count_range("k", 0.1, 1.0, 3, Some("cubic")).is_err());
    let text = r#"
[sweep]
name = "t"
base = "rbc-center-s0.481-kb1"
[axes]
"channel.height_um" = { values = [10, 20] }
"fluid.max_velocity_m_s" = { from = 0.01, to = 1, count = 3, scale = "log" }
"#;
    let s = SweepSpec::parse(text).unwrap();
    assert_eq!(s.count().unwrap(), 6);
    let p = s.points().unwrap();
    assert_eq!(p[1].name, "height_um=10,max_velocity_m_s=0.1");
    assert_eq!(p[1].overrides()[1], "fluid.max_velocity_m_s=0.1");
}

#[test]
fn zip_pairs_values_and_refuses_unequal_lengths() {
    let zip = SPEC.replace("set = [", "combine = \"zip\"\nset = [");
    let s = SweepSpec::parse(&zip).unwrap();
    let e = s.count().unwrap_err().to_string();
    assert!(
        e.contains("zip") && e.contains("cell.0.bending_multiple"),
        "{e}"
    );
    let ok = zip.replace("to = 0.95", "to = 0.6");
    let s = SweepSpec::parse(&ok).unwrap();
    assert_eq!(s.count().unwrap(), 4);
    let p = s.points().unwrap();
    assert_eq!(p[3].name, "swelling_ratio=0.6,bending_multiple=100");
}

#[test]
fn shared_last_components_use_the_full_key() {
    let text = r#"
[sweep]
name = "t"
base = "rbc-center-s0.481-kb1"
[axes]
"cell.0.center_um" = [[1.0, 2.0]]
"#;
    assert!(SweepSpec::parse(text).is_err(), "arrays are no axis values");
    let text = r#"
[sweep]
name = "t"
base = "rbc-center-s0.481-kb1"
[axes]
"cell.0.radius_um" = [2.8]
"particle.0.radius_um" = [1.0, 1.5]
"time.membrane_coupling" = ["explicit", "semi-implicit"]
"#;
    let s = SweepSpec::parse(text).unwrap();
    let p = s.points().unwrap();
    assert_eq!(
        p[3].name,
        "cell.0.radius_um=2.8,particle.0.radius_um=1.5,membrane_coupling=semi-implicit"
    );
    assert_eq!(
        p[3].overrides()[2],
        "time.membrane_coupling=\"semi-implicit\""
    );
}

#[test]
fn points_are_bounded() {
    let text = r#"
[sweep]
name = "t"
base = "rbc-center-s0.481-kb1"
[axes]
"a.a" = { from = 0, to = 999, step = 1 }
"a.b" = { from = 0, to = 999, step = 1 }
"#;
    let e = SweepSpec::parse(text)
        .unwrap()
        .count()
        .unwrap_err()
        .to_string();
    assert!(e.contains("1000000 points") && e.contains("100000"), "{e}");
}

#[test]
fn bad_specs_name_the_key() {
    let e = SweepSpec::parse(&SPEC.replace("base =", "bse ="))
        .unwrap_err()
        .to_string();
    assert!(e.contains("bse"), "{e}");
    let e = SweepSpec::parse(&SPEC.replace("name = \"t\"", "name = \"a/b\"")).unwrap_err();
    assert!(e.to_string().contains("sweep.name"), "{e}");
    let e = SweepSpec::parse(&SPEC.replace("step = 0.05", "step = 0.05, count = 3")).unwrap_err();
    assert!(e.to_string().contains("cell.0.swelling_ratio"), "{e}");
}

#[test]
fn a_bad_point_key_or_value_is_named() {
    let s = SweepSpec::parse(&SPEC.replace("cell.0.bending_multiple", "cell.0.bending_multipl"))
        .unwrap();
    let base = s.base_text().unwrap();
    let p = s.points().unwrap();
    let e = s.config_of(&base, &p[0]).unwrap_err().to_string();
    assert!(
        e.contains("`cell.0.bending_multipl`") && e.contains("point 0"),
        "{e}"
    );
    // A value out of range: refused by the build (what `run --check` does).
    let s = SweepSpec::parse(&SPEC.replace("from = 0.45", "from = 0.0")).unwrap();
    let p = s.points().unwrap();
    let e = check_point(&s, &base, &p[0]).unwrap_err();
    assert!(e.is_input());
    assert!(e.to_string().contains("`cell.0.swelling_ratio`"), "{e}");
    let e = SweepSpec::parse(&SPEC.replace("rbc-center-s0.481-kb1", "nope"))
        .unwrap()
        .base_text()
        .unwrap_err();
    assert!(e.to_string().contains("sweep.base"), "{e}");
}

#[test]
fn values_round_to_twelve_digits() {
    assert_eq!(round12(0.1 + 0.2), 0.3);
    assert_eq!(round12(0.45 + 10.0 * 0.05), 0.95);
    assert_eq!(value_text(&toml::Value::Float(1e-7)), "1e-7");
    assert_eq!(value_text(&toml::Value::Float(1.0)), "1.0");
    assert_eq!(value_text(&toml::Value::Integer(10)), "10");
}
