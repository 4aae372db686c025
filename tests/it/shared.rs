//! The shared datasets beside the repository (`../shared/data`): a test that needs them
//! fails with a message saying where they are expected, never passes by skipping.

use std::path::PathBuf;

/// `../shared/data/<rel>` (relative to the repository), which must exist.
#[track_caller]
pub fn shared_data(rel: &str) -> PathBuf {
    let root = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data"));
    let path = root.join(rel);
    assert!(
        path.exists(),
        "shared data missing: expected {} (the shared data folder beside the repository, \
         ../shared/data; see README 'Running tests')",
        path.display()
    );
    path
}
