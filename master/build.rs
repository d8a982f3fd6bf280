//! Compiles the C trampoline for the FMU's variadic logger callback (`src/logger.c`): stable Rust
//! can call a C variadic function but cannot define one.

fn main() {
    println!("cargo:rerun-if-changed=src/logger.c");
    cc::Build::new().file("src/logger.c").warnings(true).extra_warnings(true).compile("spherebot_master_logger");
}
