//! Output that never panics: stdout through a writer that treats a closed pipe as "the reader
//! has seen enough" (as ripgrep does), and stderr lines that are dropped when stderr is gone.
//!
//! A closed stdout pipe makes every later write succeed silently, so a command still ends
//! with its decision's exit code; any other write failure (a full disk, `/dev/full`) is an
//! error, which `main` turns into exit 2 with one line on stderr.

use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, Ordering};

static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);
static STDOUT_FAILED: AtomicBool = AtomicBool::new(false);

/// Whether a write to stdout has failed other than by a closed pipe (then errors go to
/// stderr only).
pub fn stdout_failed() -> bool {
    STDOUT_FAILED.load(Ordering::Relaxed)
}

/// Whether a write to stdout has found the pipe closed.
pub fn stdout_closed() -> bool {
    STDOUT_CLOSED.load(Ordering::Relaxed)
}

/// Locked stdout where a closed pipe swallows the output instead of failing.
pub struct Stdout(io::StdoutLock<'static>);

/// The program's stdout, for `writeln!`.
pub fn stdout() -> Stdout {
    Stdout(io::stdout().lock())
}

fn broken_pipe(r: io::Result<()>) -> io::Result<()> {
    match r {
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => {
            STDOUT_CLOSED.store(true, Ordering::Relaxed);
            Ok(())
        }
        Err(e) => Err(failed(e)),
        Ok(()) => Ok(()),
    }
}

/// Marks stdout as failed and names it in the error.
fn failed(e: io::Error) -> io::Error {
    STDOUT_FAILED.store(true, Ordering::Relaxed);
    io::Error::new(e.kind(), format!("cannot write to stdout: {e}"))
}

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if stdout_closed() {
            return Ok(buf.len());
        }
        match self.0.write(buf) {
            Err(e) if e.kind() == io::ErrorKind::BrokenPipe => {
                STDOUT_CLOSED.store(true, Ordering::Relaxed);
                Ok(buf.len())
            }
            Err(e) => Err(failed(e)),
            Ok(n) => Ok(n),
        }
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        if stdout_closed() {
            return Ok(());
        }
        let r = self.0.write_all(buf);
        broken_pipe(r)
    }

    fn flush(&mut self) -> io::Result<()> {
        if stdout_closed() {
            return Ok(());
        }
        let r = self.0.flush();
        broken_pipe(r)
    }
}

impl Drop for Stdout {
    fn drop(&mut self) {
        // Flushed here so that a full device is reported by the write that filled it, not
        // lost; errors at this point were already reported by `flush` in `finish`.
        let _ = self.flush();
    }
}

/// Flushes stdout; the last chance to report a write failure as an error.
pub fn finish() -> io::Result<()> {
    stdout().flush()
}

/// Writes one line on stderr; a closed or failing stderr drops it (there is nowhere left
/// to report to, and it must not panic).
pub fn err_line(args: std::fmt::Arguments<'_>) {
    let mut e = io::stderr().lock();
    let _ = e.write_fmt(args);
    let _ = e.write_all(b"\n");
}

/// `outln!` that returns an error instead of panicking (use with `?`).
macro_rules! outln {
    () => {
        ::std::io::Write::write_all(&mut $crate::cli::out::stdout(), b"\n")?
    };
    ($($arg:tt)*) => {
        {
            use ::std::io::Write as _;
            ::std::writeln!($crate::cli::out::stdout(), $($arg)*)
        }?
    };
}

/// `errln!` that never panics.
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::cli::out::err_line(::std::format_args!($($arg)*))
    };
}

pub(crate) use {errln, outln};
