//! Functions split into parts print as Rust that parses: one `fn` per part, the carry array.

use armgen::back::rust::{emit, RustOptions};
use armgen_cli::random::{random_robot, RandomRobot};

#[test]
fn split_functions_print_as_parts_that_parse() {
    let desc = random_robot(12, RandomRobot { dof: 12, ..Default::default() });
    let out = armgen::Config::from_description(desc).generate().unwrap();
    let f = out.unit.functions.iter().find(|f| f.name == "coriolis_matrix").unwrap();
    let parts = f.split().expect("a 12-DOF chain's Coriolis matrix is split").parts.len();
    let text = &emit(&out.unit, &RustOptions::default()).unwrap()[0].1;
    let file = syn::parse_file(text).expect("the split Rust parses");
    let syn::Item::Mod(m) = &file.items[0] else { panic!("one module") };
    let items = &m.content.as_ref().unwrap().1;
    let names: Vec<String> = items
        .iter()
        .filter_map(|i| if let syn::Item::Fn(f) = i { Some(f.sig.ident.to_string()) } else { None })
        .collect();
    for k in 0..parts {
        assert!(names.contains(&format!("coriolis_matrix_part{k}")), "part {k} missing");
    }
    assert!(!names.contains(&format!("coriolis_matrix_part{parts}")));
    assert!(text.contains("let mut w = [0.0; "), "the carry array");
}
