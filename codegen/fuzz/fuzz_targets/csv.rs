//! Any bytes → the identification log reader of `armgen identify` (header, rows, NaN policy,
//! bounds, and the filter and differences when derivatives are missing), compiled from
//! `cli/src/identify/data.rs` alone so the fuzz build does not pull in the command line.
//! Property: Ok or Err, never a panic, hang or unbounded allocation.
#![no_main]

#[path = "../../../cli/src/identify/data.rs"]
#[allow(dead_code)]
mod data;

libfuzzer_sys::fuzz_target!(|bytes: &[u8]| {
    if let Ok(text) = std::str::from_utf8(bytes) {
        let joints = ["joint1".to_string(), "joint2".to_string()];
        let _ = data::parse(std::path::Path::new("fuzz.csv"), text, &joints, 3, 5.0);
    }
});
