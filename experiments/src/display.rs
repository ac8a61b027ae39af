//! Rich output for evcxr notebooks: evcxr shows a cell's `EVCXR_BEGIN_CONTENT <mime>` block as
//! that content (evcxr COMMON.md, "Custom display"). Outside a notebook it is plain text.

use anyhow::{Context, Result};
use std::path::Path;

/// Show a PNG file inline.
pub fn show_png(path: &Path) -> Result<()> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    println!("EVCXR_BEGIN_CONTENT image/png\n{}\nEVCXR_END_CONTENT", base64(&bytes));
    Ok(())
}

/// Show Markdown (a results table) rendered.
pub fn show_markdown(text: &str) {
    println!("EVCXR_BEGIN_CONTENT text/markdown\n{text}\nEVCXR_END_CONTENT");
}

/// `x` with `digits` significant figures (Sm spans 1e-5 to 10 across conventions and tasks,
/// so a fixed number of decimals loses the small ones).
pub fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (digits as i64 - 1 - x.abs().log10().floor() as i64).max(0) as usize;
    format!("{x:.decimals$}")
}

/// Standard base64 with padding (RFC 4648), enough for inline images.
pub fn base64(data: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn sig_keeps_significant_figures() {
        assert_eq!(super::sig(0.000123456, 3), "0.000123");
        assert_eq!(super::sig(0.7734, 3), "0.773");
        assert_eq!(super::sig(1234.5, 3), "1234");
        assert_eq!(super::sig(0.0, 3), "0");
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (input, want) in [("", ""), ("f", "Zg=="), ("fo", "Zm8="), ("foo", "Zm9v"), ("foobar", "Zm9vYmFy")] {
            assert_eq!(super::base64(input.as_bytes()), want);
        }
    }
}
