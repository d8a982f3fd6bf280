//! The packaged FMU (`target/fmu/SphericalRobot.fmu`, built by `cargo xtask fmu` on
//! demand) as a file: its size, its stripped binary and the binary's dynamic
//! symbol table. Needs binutils' `nm`: without it the test fails, it does not skip.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ is in the workspace").to_path_buf()
}

fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) if Path::new(&d).is_absolute() => PathBuf::from(d),
        Some(d) => workspace_root().join(d),
        None => workspace_root().join("target"),
    }
}

/// Package the FMU once per process, under the same file lock as the other FMU tests.
fn fmu_zip() -> &'static Path {
    static ZIP: OnceLock<PathBuf> = OnceLock::new();
    ZIP.get_or_init(|| {
        let dir = target_dir().join("fmu");
        std::fs::create_dir_all(&dir).expect("create target/fmu");
        let lock = std::fs::File::create(dir.join(".package.lock")).expect("create the lock file");
        lock.lock().expect("lock target/fmu/.package.lock");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let out = Command::new(cargo)
            .args(["xtask", "fmu"])
            .current_dir(workspace_root())
            .output()
            .expect("run cargo xtask fmu");
        assert!(out.status.success(), "cargo xtask fmu failed:\n{}", String::from_utf8_lossy(&out.stderr));
        drop(lock);
        dir.join("SphericalRobot.fmu")
    })
}

/// Every entry of the archive: (name, uncompressed bytes).
fn entries() -> Vec<(String, Vec<u8>)> {
    let f = std::fs::File::open(fmu_zip()).expect("open the FMU");
    let mut z = zip::ZipArchive::new(f).expect("the FMU is a zip");
    (0..z.len())
        .map(|i| {
            let mut e = z.by_index(i).expect("a zip entry");
            let mut b = Vec::new();
            e.read_to_end(&mut b).expect("read a zip entry");
            (e.name().expect("a UTF-8 entry name").to_string(), b)
        })
        .collect()
}

fn binary() -> Vec<u8> {
    entries().into_iter().find(|(n, _)| n == "binaries/linux64/SphericalRobot.so").expect("the .so in the FMU").1
}

/// Section names of a little-endian ELF64 file.
fn elf_sections(b: &[u8]) -> Vec<String> {
    assert_eq!(&b[..4], b"\x7fELF", "an ELF file");
    assert_eq!(b[4], 2, "ELF64");
    let u16_at = |o: usize| u16::from_le_bytes(b[o..o + 2].try_into().unwrap()) as usize;
    let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap()) as usize;
    let u64_at = |o: usize| u64::from_le_bytes(b[o..o + 8].try_into().unwrap()) as usize;
    let (shoff, shentsize, shnum, shstrndx) = (u64_at(0x28), u16_at(0x3a), u16_at(0x3c), u16_at(0x3e));
    let header = |i: usize| shoff + i * shentsize;
    let strtab = u64_at(header(shstrndx) + 0x18);
    (0..shnum)
        .map(|i| {
            let start = strtab + u32_at(header(i));
            let end = start + b[start..].iter().position(|&c| c == 0).expect("NUL-terminated name");
            String::from_utf8_lossy(&b[start..end]).into_owned()
        })
        .collect()
}

#[test]
fn the_fmu_is_small_and_its_binary_is_stripped() {
    // Guards a regression: SphericalRobot.so carried its debug info (6.8 MB, of which 0.5 MB
    // code), and unzipping it dominated fmpy.simulate_fmu.
    let total: usize = entries().iter().map(|(_, b)| b.len()).sum();
    assert!(total < 1_500_000, "the FMU unzips to {total} bytes; it must stay under 1.5 MB");
    let so = binary();
    let sections = elf_sections(&so);
    assert!(sections.iter().any(|s| s == ".dynsym"), "the dynamic symbol table stays: {sections:?}");
    assert!(sections.iter().any(|s| s == ".text"), "{sections:?}");
    let debug: Vec<&String> = sections.iter().filter(|s| s.starts_with(".debug") || *s == ".symtab").collect();
    assert!(debug.is_empty(), "the packaged binary still has {debug:?}");
}

#[test]
fn nm_lists_exactly_the_44_functions() {
    // Guards a regression: this check passed silently when `nm` was missing.
    let dir = target_dir().join("fmu").join(format!("nm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch directory");
    let so = dir.join("SphericalRobot.so");
    std::fs::write(&so, binary()).expect("write the .so");
    let out = Command::new("nm")
        .args(["-D", "--defined-only"])
        .arg(&so)
        .output()
        .expect("`nm` (binutils) is required to check the FMU's exported symbols; install binutils");
    assert!(out.status.success(), "nm failed: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let mut funcs: Vec<&str> = text
        .lines()
        .filter_map(|l| {
            let mut p = l.split_whitespace();
            let (_addr, kind, name) = (p.next()?, p.next()?, p.next()?);
            matches!(kind, "T" | "W" | "D" | "B" | "R" | "V" | "i").then_some(name)
        })
        .collect();
    funcs.sort();
    let mut want: Vec<&str> = spherebot_fmu::exported_symbols();
    want.sort();
    assert_eq!(
        funcs, want,
        "the .so must export exactly the 44 FMI 2.0 functions (common, CS, ME) and the 75 FMI 3.0 ones"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
