//! The design cache: a design read back is the design made, bit for bit;
//! an entry that does not parse is ignored and replaced.

use flexid_estimator_codegen::{cache, discretize_default};
use model_derive::Model;

#[test]
fn a_cached_design_is_the_design_and_a_bad_entry_is_redesigned() {
    let dir = std::env::temp_dir().join(format!("flexid-cache-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    assert!(cache::enable(dir.clone()));
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/lab_arm.toml");
    let m = Model::from_path(&path).unwrap();
    assert!(cache::load(&m).is_none());
    let first = discretize_default(&m).unwrap();
    let designed = first.controller_parts().unwrap().unwrap().clone();
    let entries: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(entries.len(), 1, "one entry written");
    let read = cache::load(&m).expect("the entry reads back");
    assert_eq!(read.design, designed.design);
    assert_eq!(read.gains.0, designed.gains.0);
    assert_eq!(read.gains.1, designed.gains.1);
    // A second load installs it without designing.
    let second = discretize_default(&m).unwrap();
    assert_eq!(second.controller().unwrap().unwrap(), &designed.design);
    // Another model (here: another settling time) has another entry.
    let mut other = m.clone();
    other.controller.as_mut().unwrap().settling_time = 1.25;
    assert!(cache::load(&other).is_none());
    // A damaged entry is ignored, and the next design replaces it.
    let entry = std::fs::read_dir(&dir)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    std::fs::write(&entry, "{ not json").unwrap();
    assert!(cache::load(&m).is_none());
    let third = discretize_default(&m).unwrap();
    assert_eq!(third.controller().unwrap().unwrap(), &designed.design);
    assert!(cache::load(&m).is_some());
    let _ = std::fs::remove_dir_all(&dir);
}
