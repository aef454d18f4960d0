//! Tests of the config: parsing, overrides, errors naming the key.

use super::*;

const BASE: &str = r#"
[channel]
length_um = 20.0
height_um = 10.0
cells_per_um = 1.6
[fluid]
reynolds = 0.4
[time]
end_ms = 1.0
output_every_ms = 0.1
[[cell]]
center_um = [5.0, 5.0]
"#;

/// `--set` reaches nested tables and array elements; the resolved config
/// round-trips through its TOML text.
#[test]
fn overrides_reach_tables_and_arrays_and_the_text_round_trips() {
    let sets = [
        "time.end_ms=2.5".to_string(),
        "cell.0.bending_multiple=10".to_string(),
        "time.membrane_coupling=explicit".to_string(),
        "ib.kernel=standard4".to_string(),
    ];
    let c = Config::from_toml_with_overrides(BASE, &sets).unwrap();
    assert_eq!(c.time.end_ms, 2.5);
    assert_eq!(c.cells[0].bending_multiple, 10.0);
    assert_eq!(c.time.membrane_coupling, MembraneCoupling::Explicit);
    assert_eq!(c.ib.kernel, KernelKind::Standard4);
    let again = Config::from_toml_with_overrides(&c.to_toml(), &[]).unwrap();
    assert_eq!(again, c);
}

/// Bad overrides and unknown choices name the key and what is allowed.
#[test]
fn bad_overrides_and_choices_name_the_key() {
    let e = |s: &str| Config::from_toml_with_overrides(BASE, &[s.to_string()]).unwrap_err();
    assert_eq!(e("time.end_ms").key, "--set");
    assert_eq!(e("cell.3.nodes=4").key, "cell.3.nodes");
    assert!(e("cell.3.nodes=4").message.contains("out of range"));
    let k = e("time.membrane_coupling=implicit");
    assert_eq!(k.key, "time.membrane_coupling");
    assert!(
        k.message.contains("`explicit`") && k.message.contains("`trapezoidal`"),
        "{}",
        k.message
    );
    let k = e("cell.0.initial_shape=square");
    assert_eq!(k.key, "cell.0.initial_shape");
    assert_eq!(e("fluid.colour=3").key, "fluid.colour");
}

#[test]
fn unit_conversions_are_exact_where_they_should_be() {
    assert_eq!(s_to_ms(ms_to_s(1.0)), 1.0);
    assert_eq!(ms_to_s(2.0), 2.0 * 1e-3);
    assert_eq!(um_to_m(2.8), 2.8 * 1e-6);
}
