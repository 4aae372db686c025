//! Staff identifiers: validated names safe to use as file names and in logs.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Longest accepted staff id, in characters.
pub const MAX_STAFF_ID_LEN: usize = 64;

/// A staff member's identifier: 1 to 64 characters of `[A-Za-z0-9._-]`, not starting with
/// `.` and without `..`, so it is always a safe single path component.
///
/// ```
/// use wavegate::matcher::StaffId;
/// let id: StaffId = "alice.smith-2".parse()?;
/// assert_eq!(id.as_str(), "alice.smith-2");
/// assert!("../etc".parse::<StaffId>().is_err());
/// # Ok::<(), wavegate::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct StaffId(String);

impl StaffId {
    /// Checks `s` and wraps it.
    pub fn new(s: impl Into<String>) -> Result<Self> {
        let s = s.into();
        let bad = |why: &str| {
            Err(Error::StaffId {
                value: s.clone(),
                reason: why.to_string(),
                max: MAX_STAFF_ID_LEN,
            })
        };
        if s.is_empty() {
            return bad("it is empty");
        }
        if s.chars().count() > MAX_STAFF_ID_LEN {
            return bad("it is too long");
        }
        if let Some(c) = s
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-')))
        {
            return bad(&format!("character {c:?} is not allowed"));
        }
        if s.starts_with('.') {
            return bad("it starts with '.'");
        }
        if s.contains("..") {
            return bad("it contains '..'");
        }
        Ok(StaffId(s))
    }

    /// The id as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl FromStr for StaffId {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        StaffId::new(s)
    }
}

impl TryFrom<String> for StaffId {
    type Error = Error;
    fn try_from(s: String) -> Result<Self> {
        StaffId::new(s)
    }
}

impl TryFrom<&str> for StaffId {
    type Error = Error;
    fn try_from(s: &str) -> Result<Self> {
        StaffId::new(s)
    }
}

impl From<StaffId> for String {
    fn from(id: StaffId) -> String {
        id.0
    }
}

impl AsRef<str> for StaffId {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for StaffId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_good_ids() {
        for s in [
            "a",
            "Z9",
            "alice.smith",
            "b_2-x",
            "x.y.z",
            &"a".repeat(64),
            "a.",
        ] {
            assert_eq!(StaffId::new(s).unwrap().as_str(), s);
        }
    }

    #[test]
    fn rejects_bad_ids() {
        for s in [
            "",
            ".hidden",
            "a..b",
            "..",
            "a/b",
            "a b",
            "é",
            "a\0",
            "a\\b",
            &"a".repeat(65),
        ] {
            assert!(StaffId::new(s).is_err(), "{s:?} accepted");
        }
    }

    #[test]
    fn serde_validates() {
        let id = StaffId::new("bob").unwrap();
        assert_eq!(serde_json::to_string(&id).unwrap(), "\"bob\"");
        assert_eq!(serde_json::from_str::<StaffId>("\"bob\"").unwrap(), id);
        assert!(serde_json::from_str::<StaffId>("\"../x\"").is_err());
    }
}
