//! Link settings the optional `ale-sys` crate does not emit itself: its vendored C++ ALE needs
//! the C++ standard library and zlib.
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_ALE").is_some() {
        println!("cargo:rustc-link-lib=stdc++");
        println!("cargo:rustc-link-lib=z");
    }
}
