//! Every ```console block of README.md and docs/*.md is run and its printed
//! lines compared (trycmd: `[..]` stands for any text within a line, `...`
//! for any lines). A block shows a real run of `spherebot`, so a changed
//! number, name or message fails here until the page is changed too. The
//! commands run in a fresh directory, so the files they write go nowhere.
//! Snippets that need a second process, a second host or a ROS 2 install
//! are ```sh blocks, not run, and say so in the page.

use std::path::Path;

#[test]
fn console_blocks_print_what_the_pages_show() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf();
    let mut pages = vec![root.join("README.md")];
    let mut docs: Vec<_> = std::fs::read_dir(root.join("docs"))
        .expect("docs/")
        .map(|e| e.expect("an entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    pages.extend(docs);
    let with_console: Vec<_> =
        pages.into_iter().filter(|p| std::fs::read_to_string(p).expect("a page").contains("```console")).collect();
    assert!(!with_console.is_empty(), "no ```console block in README.md or docs/: nothing would be checked");
    let dir = std::env::temp_dir().join(format!("spherebot-snippets-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    // The commands run where the test process is: a scratch directory (the
    // only test of this binary, so no other test sees the change).
    std::env::set_current_dir(&dir).expect("cd to the scratch directory");
    let cases = trycmd::TestCases::new();
    cases.register_bin("spherebot", trycmd::cargo::cargo_bin("spherebot"));
    for p in &with_console {
        cases.case(p);
    }
    cases.run();
    let _ = std::fs::remove_dir_all(&dir);
}
