//! Any bytes → the MJCF front end (roxmltree, includes, default classes, bodies and joints,
//! geom inertias, description and tree checks). Property: it returns Ok or Err, never panics,
//! hangs or allocates without bound. (An `<include>` names a file relative to the working
//! folder; a missing one is an error like any other.)
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = armgen::front::mjcf::parse(std::path::Path::new("fuzz.xml"), text);
    }
});
