//! The committed brush catalogue in `brushes/` is exactly what `impasto brushes` generates.

mod common;

use std::path::Path;

#[test]
fn committed_catalogue_matches_the_generator() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("brushes");
    let catalogue = impasto::paint::brush::catalogue();
    assert_eq!(catalogue.len(), 9);
    for (name, images) in catalogue {
        let path = dir.join(format!("{name}.png"));
        let height = impasto::paint::brush::height_path(&path);
        assert_eq!(height, dir.join(format!("{name}.height.png")));
        for (path, generated) in [(&path, &images.opacity), (&height, &images.height)] {
            let committed = image::open(path)
                .unwrap_or_else(|e| panic!("{}: {e}; run `impasto brushes -o brushes`", path.display()));
            assert!(
                committed.color() == image::ColorType::L8 && committed.to_luma8() == *generated,
                "{} differs from the generator: run `impasto brushes -o brushes`",
                path.display()
            );
        }
    }
}

#[test]
fn brushes_command_writes_the_catalogue() {
    let dir = common::scratch("brushes-cmd");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_impasto"))
        .args(["brushes", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success());
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), 18);
    assert_eq!(names[..2], ["general-1.height.png", "general-1.png"]);
}
