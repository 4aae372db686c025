// `wavegate station` and `wavegate replay` use it (dead code until they are wired).
#[allow(dead_code)]
pub mod record;
