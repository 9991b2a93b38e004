//! Any bytes → the drive-file reader applied to planar2 (TOML, tables, keys, value checks, then
//! the description checks it re-runs: bounds and mass matrix). Property: Ok or Err, never a
//! panic, hang or unbounded allocation.
#![no_main]

use std::sync::OnceLock;

fn robot() -> &'static armgen::desc::Description {
    static ROBOT: OnceLock<armgen::desc::Description> = OnceLock::new();
    ROBOT.get_or_init(|| {
        let text = include_str!("../../../urdf/planar2.urdf");
        armgen::front::urdf::parse(std::path::Path::new("planar2.urdf"), text).expect("planar2 loads")
    })
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let mut desc = robot().clone();
        let _ = armgen::front::apply_drive(&mut desc, std::path::Path::new("fuzz.drive.toml"), text);
    }
});
