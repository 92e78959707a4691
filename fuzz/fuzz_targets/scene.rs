//! Bytes as a scene file and `--set` overrides: the text up to the first NUL byte is the scene,
//! and each NUL-separated piece after it one `--set KEY=VALUE`. Runs `Scene::parse` on the text,
//! then `Scene::load` (parse, apply the sets, check) as the CLI does.
#![no_main]

mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let mut pieces = data.split(|&b| b == 0);
    let text = pieces.next().unwrap_or_default();
    let sets: Vec<String> = pieces.map(|s| String::from_utf8_lossy(s).into_owned()).collect();
    let path = common::file("scene.toml", text);
    if let Ok(source) = std::str::from_utf8(text) {
        let _ = impasto::Scene::parse(source, Some(&path));
    }
    let _ = impasto::Scene::load(&path, &sets);
});
