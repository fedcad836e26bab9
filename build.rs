//! Link settings the optional native dependencies do not emit themselves: the vendored C++ ALE
//! (`ale`) needs the C++ standard library and zlib; tch (`torch`) sets no rpath, so the binary
//! would need LD_LIBRARY_PATH to find libtorch.
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    if std::env::var_os("CARGO_FEATURE_TORCH").is_some() {
        if let Some(dir) = std::env::var_os("LIBTORCH") {
            let lib = std::path::Path::new(&dir).join("lib");
            println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
        }
    }
    if std::env::var_os("CARGO_FEATURE_ALE").is_some() {
        println!("cargo:rustc-link-lib=stdc++");
        println!("cargo:rustc-link-lib=z");
    }
}
