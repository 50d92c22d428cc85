//! Values echoed in error messages, clipped so that a huge input does not flood the terminal.

use std::borrow::Cow;

/// Longest value, in characters, that messages echo in full.
pub const MAX_ECHO: usize = 200;

/// `s` itself when it has at most `max` characters, else its first `max` characters followed by
/// `... (N bytes in all)`.
pub fn clip(s: &str, max: usize) -> Cow<'_, str> {
    match s.char_indices().nth(max) {
        None => Cow::Borrowed(s),
        Some((at, _)) => Cow::Owned(format!("{}... ({} bytes in all)", &s[..at], s.len())),
    }
}

/// [`clip`] at [`MAX_ECHO`] characters.
pub fn echo(s: &str) -> Cow<'_, str> {
    clip(s, MAX_ECHO)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clips_long_values_only() {
        assert_eq!(clip("short", 10), "short");
        let long = "x".repeat(1000);
        let c = clip(&long, 10);
        assert!(c.starts_with("xxxxxxxxxx..."), "{c}");
        assert!(c.contains("1000 bytes"), "{c}");
        assert_eq!(clip("ééé", 2), "éé... (6 bytes in all)");
    }
}
