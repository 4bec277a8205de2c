//! Fuzz target: arbitrary bytes through the whole study loader.
//!
//! Oracles: `load_bytes` never panics (and never hangs or allocates without bound); a
//! rejection always lists at least one problem with a message; a study that loads writes back
//! with `to_toml` to text that loads again to the same content.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use optimizer::study;

/// A folder with the includes a study may name (`calibration/baseline_fit.toml` as bundled,
/// and a small parameter file), so that include merging is fuzzed too.
fn study_path() -> &'static PathBuf {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("sprag-fuzz-study-{}", std::process::id()));
        let cal = dir.join("calibration");
        std::fs::create_dir_all(&cal).expect("create the fuzz folder");
        std::fs::write(
            cal.join("baseline_fit.toml"),
            include_str!("../../studies/calibration/baseline_fit.toml"),
        )
        .expect("write the include");
        std::fs::write(
            cal.join("engine.toml"),
            "[engine]\ncontact_damping = 0.2\n[clutch]\nsprag_count = 15\n",
        )
        .expect("write the include");
        dir.join("study.toml")
    })
}

fuzz_target!(|data: &[u8]| {
    let path = study_path();
    match study::load_bytes(data, path) {
        Err(e) => {
            assert!(!e.problems.is_empty(), "a rejection without a problem");
            for p in &e.problems {
                assert!(!p.message.is_empty(), "a problem without a message: {p:?}");
            }
            let _ = e.to_string();
        }
        Ok(s) => {
            let text = study::to_toml(&s);
            let back = match study::load_str(&text, path) {
                Ok(b) => b,
                Err(e) => panic!("to_toml output does not load: {e}\n{text}"),
            };
            assert_eq!(back.name, s.name);
            assert_eq!(back.description, s.description);
            assert_eq!(back.unit_reading, s.unit_reading);
            assert_eq!(back.clutch, s.clutch);
            assert_eq!(back.types, s.types);
            assert_eq!(back.space, s.space);
            assert_eq!(back.constraints, s.constraints);
            assert_eq!(back.objectives, s.objectives);
            assert_eq!(back.search, s.search);
            assert_eq!(back.rule, s.rule);
            assert_eq!(back.selection_rule, s.selection_rule);
            assert_eq!(back.parameter_sections, s.parameter_sections);
        }
    }
});
