//! Adds `store.x` (the image stays in flash bank 1, away from the settings
//! store) to the firmware image's link; nothing for host builds.

use std::{env, fs, path::PathBuf};

fn main() {
    println!("cargo:rerun-if-changed=store.x");
    println!("cargo:rerun-if-changed=build.rs");
    if env::var("CARGO_CFG_TARGET_OS").as_deref() != Ok("none") {
        return;
    }
    let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("store.x", out.join("store.x")).expect("store.x is in the crate");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rustc-link-arg-bins=-Tstore.x");
}
