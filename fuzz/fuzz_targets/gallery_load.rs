//! Fuzzes the gallery loader: a gallery directory built from fuzzed bytes (manifest,
//! thresholds, model.bin, templates.bin, crops, TAG, CURRENT; see `wavegate_fuzz::unpack`),
//! optionally signed with the fuzz key so the parsers behind the integrity tag are reached,
//! then opened through the public API. Any outcome but a panic (or a hang) is fine.
#![no_main]

use libfuzzer_sys::fuzz_target;
use wavegate::gallery::{Key, tag_file_for};
use wavegate::gallery::{Gallery, peek_acquisition};
use wavegate_fuzz::{FUZZ_KEY, OWN_CURRENT, SIGN, unpack};

fuzz_target!(|data: &[u8]| {
    let mut archive = unpack(data);
    let Ok(dir) = tempfile::tempdir() else {
        return;
    };
    let root = dir.path().join("g");
    let vdir = root.join("versions/v1");
    if std::fs::create_dir_all(vdir.join("crops")).is_err() {
        return;
    }
    let current = archive.files.remove("CURRENT");
    let current = match (archive.flags & OWN_CURRENT != 0, current) {
        (true, Some(c)) => c,
        _ => b"v1".to_vec(),
    };
    let key = Key::from_bytes(FUZZ_KEY).expect("the fuzz key is 32 bytes");
    if archive.flags & SIGN != 0 {
        archive.files.remove("TAG");
        let tag = tag_file_for(&key, &archive.files).expect("a tag record serialises");
        archive.files.insert("TAG".into(), tag);
    }
    for (name, bytes) in &archive.files {
        if std::fs::write(vdir.join(name), bytes).is_err() {
            return;
        }
    }
    if std::fs::write(root.join("CURRENT"), &current).is_err() {
        return;
    }
    let _ = peek_acquisition(&root);
    if let Ok(gallery) = Gallery::open(&root, &key) {
        let _ = gallery.threshold();
        for staff in &gallery.manifest().staff {
            if let Ok(id) = wavegate::matcher::StaffId::new(staff.id.as_str()) {
                let _ = gallery.crops(&id);
            }
        }
    }
});
