//! Image inputs named on the command line: a path, or `-` for one image on stdin (a camera
//! pipeline piping frames).

use std::path::Path;

use wavegate::Plane;
use wavegate::gallery::{ProbeImage, probe_image_from_bytes, read_image};
use wavegate::imageio::{Limits, read_bytes_from_reader, read_grey, read_grey_from_reader};

/// The name an image read from stdin goes by in messages and in the audit log.
pub(super) const STDIN_NAME: &str = "<stdin>";

/// True when the argument asks for stdin.
pub(super) fn is_stdin(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// The grey image at `path`, or the one on stdin for `-`.
pub(super) fn read_grey_input(path: &Path, limits: &Limits) -> wavegate::Result<Plane<u8>> {
    if is_stdin(path) {
        read_grey_from_reader(std::io::stdin().lock(), STDIN_NAME, limits)
    } else {
        read_grey(path, limits)
    }
}

/// The probe image at `path` (with the SHA-256 of its bytes), or the one on stdin for `-`.
pub(super) fn read_probe_input(path: &Path, limits: &Limits) -> wavegate::Result<ProbeImage> {
    if is_stdin(path) {
        let bytes = read_bytes_from_reader(std::io::stdin().lock(), STDIN_NAME, limits)?;
        probe_image_from_bytes(&bytes, STDIN_NAME, limits)
    } else {
        read_image(path, limits)
    }
}
