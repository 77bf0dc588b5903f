//! PNG (twice the SVG's size) and PDF copies of a figure, drawn from its SVG by resvg and
//! svg2pdf with the font the binary carries (DejaVu Sans as the sans-serif family), so that no
//! system font is needed and the three files show the same figure.

use anyhow::{anyhow, Result};
use resvg::{tiny_skia, usvg};
use std::sync::{Arc, OnceLock};

fn options() -> &'static usvg::Options<'static> {
    static OPTIONS: OnceLock<usvg::Options<'static>> = OnceLock::new();
    OPTIONS.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        for face in [dejavu::sans::regular(), dejavu::sans::bold(), dejavu::sans::oblique()] {
            db.load_font_data(face.to_vec());
        }
        db.set_sans_serif_family("DejaVu Sans");
        usvg::Options { fontdb: Arc::new(db), font_family: "DejaVu Sans".into(), ..usvg::Options::default() }
    })
}

fn tree(svg: &str) -> Result<usvg::Tree> {
    usvg::Tree::from_str(svg, options()).map_err(|e| anyhow!("a figure's SVG does not parse: {e}"))
}

/// The figure as PNG, at twice its size.
pub fn png(svg: &str) -> Result<Vec<u8>> {
    let t = tree(svg)?;
    let size = t.size().to_int_size();
    let mut pixmap =
        tiny_skia::Pixmap::new(size.width() * 2, size.height() * 2).ok_or_else(|| anyhow!("an empty figure"))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(&t, tiny_skia::Transform::from_scale(2.0, 2.0), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| anyhow!("cannot encode a figure as PNG: {e}"))
}

/// The figure as PDF (text as outlines of the carried font).
pub fn pdf(svg: &str) -> Result<Vec<u8>> {
    svg2pdf::to_pdf(&tree(svg)?, svg2pdf::ConversionOptions::default(), svg2pdf::PageOptions::default())
        .map_err(|e| anyhow!("cannot convert a figure to PDF: {e}"))
}
