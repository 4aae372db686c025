//! A bounded store of whole datagrams held for later (before the frame size is known, or
//! from a source not locked yet), reusing its buffers.

use std::time::Instant;

/// Datagrams with their arrival instants, oldest first, at most `limit` of them.
#[derive(Debug, Default)]
pub(crate) struct Held {
    items: Vec<(Instant, Vec<u8>)>,
    len: usize,
}

impl Held {
    /// Packets held.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// Holds a copy of `bytes`; returns false (holding nothing) when `limit` are held.
    pub(crate) fn push(&mut self, bytes: &[u8], now: Instant, limit: usize) -> bool {
        if self.len >= limit {
            return false;
        }
        if self.len == self.items.len() {
            self.items.push((now, Vec::new()));
        }
        let (at, buf) = &mut self.items[self.len];
        *at = now;
        buf.clear();
        buf.extend_from_slice(bytes);
        self.len += 1;
        true
    }

    /// Forgets every packet (keeping the buffers); returns how many there were.
    pub(crate) fn clear(&mut self) -> usize {
        std::mem::take(&mut self.len)
    }

    /// The held packets, oldest first.
    pub(crate) fn iter(&self) -> impl Iterator<Item = (Instant, &[u8])> {
        self.items[..self.len]
            .iter()
            .map(|(at, b)| (*at, b.as_slice()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_up_to_the_limit_and_reuses_buffers_after_clear() {
        let t = Instant::now();
        let mut held = Held::default();
        assert!(held.push(b"ab", t, 2));
        assert!(held.push(b"cde", t, 2));
        assert!(!held.push(b"f", t, 2));
        let got: Vec<&[u8]> = held.iter().map(|(_, b)| b).collect();
        assert_eq!(got, [&b"ab"[..], &b"cde"[..]]);
        assert_eq!(held.clear(), 2);
        assert!(held.push(b"g", t, 2));
        assert_eq!(
            held.iter().map(|(_, b)| b.to_vec()).collect::<Vec<_>>(),
            [b"g"]
        );
    }
}
