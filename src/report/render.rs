//! PNG (twice a screen figure's size, 300 dpi of a paper figure's points) and PDF copies of a
//! figure, drawn from its SVG by resvg and svg2pdf with the font the binary carries (DejaVu
//! Sans as the sans-serif family), so that no system font is needed and the three files show
//! the same figure.

use crate::report::pdf;
use crate::report::plot::Look;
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

/// The figure's PNG and PDF copies, from one parse of its SVG.
pub fn copies(svg: &str, look: Look) -> Result<(Vec<u8>, Vec<u8>)> {
    let t = tree(svg)?;
    let (png, pdf) = rayon::join(|| png_of(&t, look), || pdf_of(&t));
    Ok((png?, pdf?))
}

/// The figure as PNG at the look's scale, with its resolution recorded where the look has one.
pub fn png(svg: &str, look: Look) -> Result<Vec<u8>> {
    png_of(&tree(svg)?, look)
}

fn png_of(t: &usvg::Tree, look: Look) -> Result<Vec<u8>> {
    let (scale, dpi) = (look.sizes().png_scale, look.sizes().png_dpi);
    let size = t.size();
    let (w, h) = ((size.width() * scale).ceil() as u32, (size.height() * scale).ceil() as u32);
    let mut pixmap = tiny_skia::Pixmap::new(w, h).ok_or_else(|| anyhow!("an empty figure"))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(t, tiny_skia::Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    if let Some(dpi) = dpi {
        let per_metre = (dpi as f64 / 0.0254).round() as u32;
        enc.set_pixel_dims(Some(png::PixelDimensions { xppu: per_metre, yppu: per_metre, unit: png::Unit::Meter }));
    }
    // The background is opaque white, so the premultiplied pixels are the straight ones.
    let encoded = enc.write_header().and_then(|mut wr| wr.write_image_data(pixmap.data()));
    encoded.map_err(|e| anyhow!("cannot encode a figure as PNG: {e}"))?;
    Ok(out)
}

/// The figure as PDF, one point per unit of the SVG, its text as the carried font's outlines:
/// usvg writes the parsed figure back with every text turned into paths, so svg2pdf needs no
/// font of its own (nor the font-subsetting crates that embedding text would build).
pub fn pdf(svg: &str) -> Result<Vec<u8>> {
    pdf_of(&tree(svg)?)
}

fn pdf_of(t: &usvg::Tree) -> Result<Vec<u8>> {
    // Uncompressed, so that `pdf::deflated` compresses the streams at its faster level; the
    // resource entries are sorted after, over the smaller file (sorting moves no byte).
    let options = svg2pdf::ConversionOptions { compress: false, ..svg2pdf::ConversionOptions::default() };
    let plain = svg2pdf::to_pdf(&outlined(t)?, options, svg2pdf::PageOptions::default())
        .map_err(|e| anyhow!("cannot convert a figure to PDF: {e}"))?;
    Ok(pdf::sorted_resources(pdf::deflated(&plain)?))
}

/// The figure with every text as the outlines of its glyphs.
fn outlined(t: &usvg::Tree) -> Result<usvg::Tree> {
    // A thousandth of a point is far below what print resolves, and keeps the outlines small.
    let written =
        usvg::WriteOptions { coordinates_precision: 3, transforms_precision: 4, ..usvg::WriteOptions::default() };
    let text = t.to_string(&written);
    usvg::Tree::from_str(&text, &usvg::Options::default())
        .map_err(|e| anyhow!("a figure's outlined SVG does not parse: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_is_the_same_pdf_every_time() {
        // Many shapes of distinct opacity: many resource entries whose HashMap order varies.
        let shapes: String = (0..24)
            .map(|i| format!(r#"<rect x="{i}" y="{i}" width="10" height="10" fill-opacity="0.{i:02}"/>"#))
            .collect();
        let svg = format!(r#"<svg xmlns="http://www.w3.org/2000/svg" width="60" height="60">{shapes}</svg>"#);
        let first = pdf(&svg).unwrap();
        for _ in 0..8 {
            assert!(pdf(&svg).unwrap() == first, "the same SVG gave another PDF");
        }
        let raw = svg2pdf::to_pdf(&tree(&svg).unwrap(), Default::default(), Default::default()).unwrap();
        assert_eq!(raw.len(), pdf::sorted_resources(raw.clone()).len(), "sorting moves no byte in or out");
    }

    /// The PDF's outlines are the text: drawn, they give the pixels the text gives.
    #[test]
    fn outlined_text_draws_as_the_text_does() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="200" height="40"><text x="4" y="28" font-family="sans-serif" font-size="20">l_mean α 0.25</text></svg>"#;
        let draw = |t: &usvg::Tree| {
            let mut p = tiny_skia::Pixmap::new(200, 40).unwrap();
            resvg::render(t, tiny_skia::Transform::identity(), &mut p.as_mut());
            p.data().to_vec()
        };
        let parsed = tree(svg).unwrap();
        let (text, outlines) = (draw(&parsed), draw(&outlined(&parsed).unwrap()));
        let inked = text.chunks(4).filter(|p| p[3] > 0).count();
        assert!(inked > 200, "the text draws ({inked} pixels)");
        let off = text.iter().zip(&outlines).filter(|(a, b)| a.abs_diff(**b) > 8).count();
        assert!(off * 100 < inked, "{off} of {inked} pixels differ");
        assert!(!String::from_utf8_lossy(&pdf(svg).unwrap()).contains("/Font"), "no font in the PDF");
    }
}
