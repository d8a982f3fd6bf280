//! Keep the FMU's dynamic symbol table to the 34 FMI functions: fmi-sys
//! compiles a C helper (`callback_log`) into a static archive, whose symbols
//! would otherwise be exported from the cdylib too.
fn main() {
    println!("cargo:rustc-cdylib-link-arg=-Wl,--exclude-libs,ALL");
    println!("cargo:rerun-if-changed=build.rs");
}
