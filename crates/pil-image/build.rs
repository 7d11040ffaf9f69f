//! Puts `memory.x` (the mps2-an386 memory map) where cortex-m-rt's `link.x`
//! finds it, for the target build.
use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=memory.x");
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() != Ok("none") {
        return;
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::copy("memory.x", out.join("memory.x")).expect("memory.x is in the crate");
    println!("cargo:rustc-link-search={}", out.display());
}
