//! Unit tests of the block parser and the checks.
use super::*;

#[test]
fn blocks_are_found_with_their_bodies() {
    let t = "a\n<!-- generated: faults -->\nx\ny\n<!-- end generated -->\nb\n";
    let b = blocks(Path::new("t.md"), t).unwrap();
    assert_eq!(b.len(), 1);
    assert_eq!(b[0].name, "faults");
    assert_eq!(b[0].line, 2);
    assert_eq!(&t[b[0].body.clone()], "x\ny\n");
}

#[test]
fn an_unclosed_or_nested_block_is_an_error() {
    let open = "<!-- generated: faults -->\nx\n";
    assert!(
        blocks(Path::new("t.md"), open)
            .unwrap_err()
            .contains("no `<!-- end")
    );
    let nested = "<!-- generated: a -->\n<!-- generated: b -->\n<!-- end generated -->\n";
    assert!(
        blocks(Path::new("t.md"), nested)
            .unwrap_err()
            .contains("inside")
    );
    let stray = "<!-- end generated -->\n";
    assert!(blocks(Path::new("t.md"), stray).is_err());
}

#[test]
fn design_citations_are_parsed() {
    // Written with escapes so that this file cites no section itself.
    let t = "// see docs/design.md \u{a7}7 and DESIGN \u{a7}2.\n\
             // \u{a7} 3 alone, paper \u{a7}4\n(design.md \u{a7}10)";
    assert_eq!(design_citations(t), vec![(1, 7), (1, 2), (3, 10)]);
}

#[test]
fn table_ids_take_the_first_column() {
    let t = "Measured …\n\n| benchmark | median |\n|---|---|\n| `a/b` | 1 ns |\n| `c/d` | 2 µs |\n";
    assert_eq!(table_ids(t), vec!["a/b".to_string(), "c/d".to_string()]);
}

#[test]
fn times_have_three_significant_digits() {
    assert_eq!(time(123.4), "123 ns");
    assert_eq!(time(10.64), "10.6 ns");
    assert_eq!(time(6_390_000.0), "6.39 ms");
    assert_eq!(time(702.0e3), "702 µs");
    assert_eq!(thousands(1051), "1,051");
    assert_eq!(thousands(999), "999");
    assert_eq!(thousands(1_234_567), "1,234,567");
}

#[test]
fn links_skip_code_and_urls() {
    let t = "![f](figures/a.png) [x](http://e.org)\n```\n[y](nope.md)\n```\n[z](design.md#s)\n";
    assert_eq!(
        link_targets(t),
        vec![(1, "figures/a.png".into()), (5, "design.md".into())]
    );
}

#[test]
fn broken_links_and_tracker_text_are_found() {
    let dir = std::env::temp_dir().join(format!("xtask-docs-{}", std::process::id()));
    fs::create_dir_all(dir.join("docs")).unwrap();
    fs::write(dir.join("docs/ok.md"), "# ok\n").unwrap();
    let readme = dir.join("README.md");
    fs::write(
        &readme,
        "[ok](docs/ok.md) [gone](docs/gone.md)\nas issue \x37 said\nsee DESIGN\x2emd\nfine: issue tracker\n",
    )
    .unwrap();
    let bad = check_pages(&dir, std::slice::from_ref(&readme)).unwrap();
    fs::remove_dir_all(&dir).unwrap();
    assert_eq!(bad.len(), 3, "{bad:?}");
    assert!(bad[0].contains("README.md:1") && bad[0].contains("docs/gone.md"));
    assert!(bad[1].contains("README.md:2"));
    assert!(bad[2].contains("README.md:3"));
}
