//! Links libipopt when the `ipopt` feature is on. The library directory comes from
//! `IPOPT_LIB_DIR` if set, else from `pkg-config` if it knows ipopt, else the linker's default
//! search path (where Debian's coinor-libipopt-dev puts it).

use std::process::Command;

fn main() {
    println!("cargo:rerun-if-env-changed=IPOPT_LIB_DIR");
    if std::env::var_os("CARGO_FEATURE_IPOPT").is_none() {
        return;
    }
    if let Some(dir) = std::env::var_os("IPOPT_LIB_DIR") {
        println!("cargo:rustc-link-search=native={}", dir.to_string_lossy());
    } else if let Ok(out) = Command::new("pkg-config").args(["--libs-only-L", "ipopt"]).output() {
        if out.status.success() {
            for dir in String::from_utf8_lossy(&out.stdout).split_whitespace().filter_map(|t| t.strip_prefix("-L")) {
                println!("cargo:rustc-link-search=native={dir}");
            }
        }
    }
    println!("cargo:rustc-link-lib=dylib=ipopt");
}
