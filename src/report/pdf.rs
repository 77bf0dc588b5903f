//! svg2pdf's PDF made fit to ship: the same bytes every time, and its streams compressed by a
//! faster deflate than svg2pdf's own. Both work on the layout pdf-writer 0.12 writes (a dict
//! `<<\n  /Length N …\n>>\nstream\n`, data, `\nendstream`; a cross-reference table of
//! 20-byte entries; `startxref`), and refuse any other.

use anyhow::{anyhow, Result};

/// svg2pdf 0.13 writes the entries of each resource dictionary (`/xo2 12 0 R` …) in the order
/// of a `HashMap`, which changes from run to run. Sorting each run of such lines, outside
/// streams, makes the same figure the same bytes; it moves no byte across an object
/// boundary, so the cross-reference offsets stay right.
pub fn sorted_resources(pdf: Vec<u8>) -> Vec<u8> {
    let is_entry = |l: &[u8]| {
        let t = l.trim_ascii_start();
        t.len() < l.len()
            && t.starts_with(b"/")
            && t.ends_with(b" 0 R")
            && t.iter().all(|&b| b.is_ascii_graphic() || b == b' ')
    };
    let mut lines: Vec<&[u8]> = pdf.split(|&b| b == b'\n').collect();
    let (mut i, mut in_stream) = (0, false);
    while i < lines.len() {
        let l = lines[i];
        if in_stream {
            in_stream = l != b"endstream";
        } else if l.ends_with(b"stream") {
            in_stream = true;
        } else if is_entry(l) {
            let end = (i..lines.len()).find(|&j| !is_entry(lines[j])).unwrap_or(lines.len());
            lines[i..end].sort_unstable();
            i = end;
            continue;
        }
        i += 1;
    }
    lines.join(&b'\n')
}

/// Deflate level of the streams: svg2pdf's level 6 was a fifth of a report's time. On the
/// default experiment's five figures (1.9 MB of streams) level 2 took 26 ms against 129 ms,
/// for 1.13× the bytes (485 KB against 430 KB); level 1 was 18 ms but 1.37×.
const LEVEL: u8 = 2;

const DICT: &[u8] = b"<<\n  /Length ";
const DATA: &[u8] = b"\n>>\nstream\n";

/// `pdf` (written with svg2pdf's `compress: false`) with every stream that has no filter
/// deflated at `LEVEL`, and its cross-reference table and `startxref` moved to match.
pub fn deflated(pdf: &[u8]) -> Result<Vec<u8>> {
    let odd = |what: &str| anyhow!("svg2pdf wrote a PDF this code does not know: {what}");
    let xref = last_number(pdf, b"startxref\n").ok_or_else(|| odd("no startxref"))?;
    if pdf.get(xref..xref + 5) != Some(b"xref\n") {
        return Err(odd("startxref does not point at the table"));
    }
    let mut out = Vec::with_capacity(pdf.len() / 3);
    // (old offset, growth): bytes from the old offset on moved by `growth`.
    let mut moved: Vec<(usize, isize)> = Vec::new();
    let mut at = 0;
    while let Some(found) = find(&pdf[at..xref], DATA).map(|f| at + f) {
        let dict = rfind(&pdf[at..found], DICT).map(|d| at + d).ok_or_else(|| odd("a stream without /Length"))?;
        let digits = dict + DICT.len();
        let len_end = digits + pdf[digits..].iter().take_while(|b| b.is_ascii_digit()).count();
        let len: usize = std::str::from_utf8(&pdf[digits..len_end])
            .ok()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| odd("a stream's /Length"))?;
        let start = found + DATA.len();
        let end = start + len;
        if pdf.get(end..end + 10) != Some(b"\nendstream") {
            return Err(odd("a stream that does not end where its /Length says"));
        }
        if find(&pdf[dict..found], b"/Filter").is_some() {
            out.extend_from_slice(&pdf[at..end]);
        } else {
            let z = miniz_oxide::deflate::compress_to_vec_zlib(&pdf[start..end], LEVEL);
            out.extend_from_slice(&pdf[at..digits]);
            out.extend_from_slice(format!("{}\n  /Filter /FlateDecode", z.len()).as_bytes());
            out.extend_from_slice(&pdf[len_end..start]);
            out.extend_from_slice(&z);
            moved.push((end, out.len() as isize - end as isize));
        }
        at = end;
    }
    out.extend_from_slice(&pdf[at..xref]);
    let new_at = |old: usize| old as isize + moved.iter().take_while(|m| m.0 <= old).last().map_or(0, |m| m.1);
    let new_xref = out.len();
    let table = &pdf[xref..];
    let head_end = find(table, b"\n").and_then(|a| find(&table[a + 1..], b"\n").map(|b| a + b + 2));
    let head_end = head_end.ok_or_else(|| odd("the table's header"))?;
    let count: usize = std::str::from_utf8(&table[5..head_end - 1])
        .ok()
        .and_then(|s| s.strip_prefix("0 "))
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| odd("the table's size"))?;
    out.extend_from_slice(&table[..head_end]);
    let entries = table.get(head_end..head_end + 20 * count).ok_or_else(|| odd("a short table"))?;
    for e in entries.chunks_exact(20) {
        if e[17] == b'n' {
            let old: usize =
                std::str::from_utf8(&e[..10]).ok().and_then(|s| s.parse().ok()).ok_or_else(|| odd("an offset"))?;
            out.extend_from_slice(format!("{:010}", new_at(old)).as_bytes());
            out.extend_from_slice(&e[10..]);
        } else {
            out.extend_from_slice(e);
        }
    }
    let rest = &table[head_end + 20 * count..];
    let tail = rfind(rest, b"startxref\n").ok_or_else(|| odd("no startxref"))? + 10;
    out.extend_from_slice(&rest[..tail]);
    out.extend_from_slice(format!("{new_xref}\n%%EOF").as_bytes());
    Ok(out)
}

/// The number after the last `key`.
fn last_number(pdf: &[u8], key: &[u8]) -> Option<usize> {
    let at = rfind(pdf, key)? + key.len();
    let digits: Vec<u8> = pdf[at..].iter().copied().take_while(u8::is_ascii_digit).collect();
    std::str::from_utf8(&digits).ok()?.parse().ok()
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn rfind(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).rposition(|w| w == needle)
}

#[cfg(test)]
mod tests {
    use super::*;
    use resvg::usvg;

    /// The streams of `pdf` in order, inflated where deflated, and each object's offset as
    /// the table gives it, checked to point at the object.
    fn streams(pdf: &[u8]) -> Vec<Vec<u8>> {
        let xref = last_number(pdf, b"startxref\n").unwrap();
        assert_eq!(&pdf[xref..xref + 5], b"xref\n");
        let head = xref + 5;
        let entries = head + find(&pdf[head..], b"\n").unwrap() + 1;
        let count: usize = std::str::from_utf8(&pdf[head + 2..entries - 1]).unwrap().parse().unwrap();
        for (k, e) in pdf[entries..entries + 20 * count].chunks_exact(20).enumerate() {
            if e[17] == b'n' {
                let off: usize = std::str::from_utf8(&e[..10]).unwrap().parse().unwrap();
                assert!(pdf[off..].starts_with(format!("{k} 0 obj").as_bytes()), "object {k} is not at {off}");
            }
        }
        let mut out = Vec::new();
        let mut at = 0;
        while let Some(f) = find(&pdf[at..xref], DATA) {
            let found = at + f;
            let dict = rfind(&pdf[..found], DICT).unwrap();
            let len: usize = std::str::from_utf8(&pdf[dict + DICT.len()..found])
                .unwrap()
                .split('\n')
                .next()
                .unwrap()
                .parse()
                .unwrap();
            let data = &pdf[found + DATA.len()..found + DATA.len() + len];
            out.push(if find(&pdf[dict..found], b"/FlateDecode").is_some() {
                miniz_oxide::inflate::decompress_to_vec_zlib(data).unwrap()
            } else {
                data.to_vec()
            });
            at = found + DATA.len() + len;
        }
        out
    }

    #[test]
    fn deflated_streams_hold_what_svg2pdf_compressed() {
        let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" width="120" height="80"><rect x="0" y="0" width="120" height="80" fill="#FFFFFF"/><polygon fill-opacity="0.12" fill="#E69F00" points="5,50 20,10 40,30 60,5 75,55"/><polyline fill="none" stroke="#000" points="0,0 30,40 60,20 90,70 120,10"/><g opacity="0.5"><circle cx="60" cy="40" r="20" fill="#56B4E9"/></g></svg>"##;
        let tree = usvg::Tree::from_str(svg, &usvg::Options::default()).unwrap();
        let convert = |compress| {
            let options = svg2pdf::ConversionOptions { compress, ..Default::default() };
            sorted_resources(svg2pdf::to_pdf(&tree, options, Default::default()).unwrap())
        };
        let (theirs, plain) = (convert(true), convert(false));
        let ours = deflated(&plain).unwrap();
        let (a, b) = (streams(&theirs), streams(&ours));
        assert!(a.len() >= 2, "a page and a group: {} streams", a.len());
        assert_eq!(a, b, "the same content");
        assert!(ours.len() < plain.len(), "compressed: {} of {} bytes", ours.len(), plain.len());
        assert_eq!(streams(&plain), b);
    }

    #[test]
    fn a_pdf_of_another_layout_is_refused() {
        assert!(deflated(b"%PDF-1.7\n1 0 obj\n<< >>\nendobj\n").is_err(), "no table");
        let with_length = |n: usize| {
            let body = format!("%PDF-1.7\n1 0 obj\n<<\n  /Length {n}\n>>\nstream\nabc\nendstream\nendobj\n");
            let table =
                "xref\n0 2\n0000000000 65535 f\r\n0000000009 00000 n\r\ntrailer\n<<\n  /Size 2\n>>\nstartxref\n";
            format!("{body}{table}{}\n%%EOF", body.len()).into_bytes()
        };
        let ok = deflated(&with_length(3)).unwrap();
        assert_eq!(streams(&ok), vec![b"abc".to_vec()]);
        assert!(deflated(&with_length(99)).is_err(), "a /Length past the data");
        assert!(deflated(&with_length(2)).is_err(), "a /Length short of the data");
    }
}
