//! Renders one depth image of workpiece 1 from the default oblique pose (the simulated
//! Kinect v2-like camera of msp-plant), fits the hole's features from it, and writes the
//! image as a PNG with the fitted features drawn on it: `A` and `C` in red, `B` in blue, the
//! true ones as white dots; and beside it (`_zoom.png`) the mouth's neighbourhood, 80
//! pixels a side, magnified 4 times.
//!
//! ```text
//! cargo run -p msp-vision --example depth_png [OUT.png]
//! ```
//!
//! The PNG is written by a few lines here (stored deflate blocks, no compression): the
//! workspace needs no image crate for one picture.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_plant::{DepthCamera, DepthCameraConfig, HoleScene, Workpiece, WorkpieceConfig};
use msp_vision::{DepthView, ExtractConfig, Extractor};
use nalgebra::{Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "target/depth.png".into());
    let mouth = Vector2::new(0.32, 0.0);
    let camera = DepthCamera::new(DepthCameraConfig::kinect_default(mouth)).unwrap();
    let scene = HoleScene {
        mouth,
        axis: Vector2::x(),
        workpiece: WorkpieceConfig::paper_1(),
        tool_tip: Some(mouth - Vector2::new(0.15, 0.0)),
    };
    let mut image = camera.image();
    camera
        .render(&scene, &mut ChaCha8Rng::seed_from_u64(7), &mut image)
        .unwrap();
    let cfg = camera.config();
    let view = DepthView {
        width: image.width,
        height: image.height,
        depth_m: &image.depth_m,
    };
    let x = Extractor::new(ExtractConfig::default())
        .extract(&view, &cfg.intrinsics, &cfg.camera_in_task, &mouth)
        .unwrap();
    // The depths as grey levels (near is light), lost pixels black.
    let (w, h) = (image.width as usize, image.height as usize);
    let (near, far) = (0.35f32, 0.65f32);
    let mut rgb = vec![0u8; w * h * 3];
    for (k, d) in image.depth_m.iter().enumerate() {
        if d.is_finite() {
            let g = (255.0 * (1.0 - ((d - near) / (far - near)).clamp(0.0, 1.0))) as u8;
            rgb[3 * k..3 * k + 3].copy_from_slice(&[g, g, g]);
        }
    }
    // A feature (section plane, z = 0) as a pixel.
    let pixel = |p: &Vector2<f64>| {
        let c = cfg
            .camera_in_task
            .inverse()
            .transform_point(&Vector3::new(p.x, p.y, 0.0));
        cfg.intrinsics.project(&c)
    };
    let mut mark = |p: &Vector2<f64>, colour: [u8; 3], size: i64| {
        let Some((u, v)) = pixel(p) else { return };
        let (u, v) = (u.round() as i64, v.round() as i64);
        for d in -size..=size {
            for (du, dv) in [(d, 0), (0, d)] {
                let (uu, vv) = (u + du, v + dv);
                if (0..w as i64).contains(&uu) && (0..h as i64).contains(&vv) {
                    let k = 3 * (vv as usize * w + uu as usize);
                    rgb[k..k + 3].copy_from_slice(&colour);
                }
            }
        }
    };
    let f = x.features;
    for (i, colour) in [(0, [255, 40, 40]), (2, [60, 120, 255]), (4, [255, 40, 40])] {
        mark(&Vector2::new(f[i], f[i + 1]), colour, 3);
    }
    let t = *Workpiece::new(&WorkpieceConfig::paper_1())
        .unwrap()
        .features();
    for p in [t.a(), t.b(), t.c()] {
        mark(&(mouth + p), [255, 255, 255], 1);
    }
    std::fs::write(&out, png(w as u32, h as u32, &rgb)).unwrap();
    // The mouth's neighbourhood, 80 pixels a side, magnified 4 times.
    let (cu, cv) = pixel(&mouth).unwrap();
    let (side, zoom) = (80usize, 4usize);
    let (u0, v0) = (
        (cu as usize).saturating_sub(side / 2).min(w - side),
        (cv as usize).saturating_sub(side / 2).min(h - side),
    );
    let mut crop = vec![0u8; side * zoom * side * zoom * 3];
    for y in 0..side * zoom {
        for x in 0..side * zoom {
            let k = 3 * ((v0 + y / zoom) * w + u0 + x / zoom);
            let o = 3 * (y * side * zoom + x);
            crop[o..o + 3].copy_from_slice(&rgb[k..k + 3]);
        }
    }
    let zoomed = out.replace(".png", "_zoom.png");
    let edge = (side * zoom) as u32;
    std::fs::write(&zoomed, png(edge, edge, &crop)).unwrap();
    let worst = [t.a(), t.b(), t.c()]
        .iter()
        .enumerate()
        .map(|(i, p)| (Vector2::new(f[2 * i], f[2 * i + 1]) - (mouth + *p)).norm())
        .fold(0.0, f64::max);
    println!(
        "wrote {out} and {zoomed}: {} x {} pixels; fitted A ({:.2}, {:.2}) mm, B ({:.2}, {:.2}) mm, C ({:.2}, {:.2}) mm from the mouth, {:.2} mm from the truth at worst; {} face, {} rim, {} wall, {} floor points",
        w,
        h,
        (f[0] - mouth.x) * 1e3,
        (f[1] - mouth.y) * 1e3,
        (f[2] - mouth.x) * 1e3,
        (f[3] - mouth.y) * 1e3,
        (f[4] - mouth.x) * 1e3,
        (f[5] - mouth.y) * 1e3,
        worst * 1e3,
        x.points[0],
        x.points[1],
        x.points[2],
        x.points[3],
    );
}

/// An RGB PNG, its image data in stored (uncompressed) deflate blocks.
fn png(width: u32, height: u32, rgb: &[u8]) -> Vec<u8> {
    let mut raw = Vec::with_capacity(rgb.len() + height as usize);
    for row in rgb.chunks(3 * width as usize) {
        raw.push(0); // no filter
        raw.extend_from_slice(row);
    }
    let mut z = vec![0x78, 0x01];
    let mut blocks = raw.chunks(65_535).peekable();
    while let Some(b) = blocks.next() {
        z.push(u8::from(blocks.peek().is_none()));
        let n = b.len() as u16;
        z.extend_from_slice(&n.to_le_bytes());
        z.extend_from_slice(&(!n).to_le_bytes());
        z.extend_from_slice(b);
    }
    let (mut a, mut b) = (1u32, 0u32);
    for x in &raw {
        a = (a + u32::from(*x)) % 65_521;
        b = (b + a) % 65_521;
    }
    z.extend_from_slice(&((b << 16) | a).to_be_bytes());
    let mut out = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]); // 8-bit RGB
    for (kind, data) in [(b"IHDR", &ihdr[..]), (b"IDAT", &z[..]), (b"IEND", &[][..])] {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let start = out.len();
        out.extend_from_slice(kind);
        out.extend_from_slice(data);
        let crc = crc32(&out[start..]);
        out.extend_from_slice(&crc.to_be_bytes());
    }
    out
}

/// CRC-32 (IEEE), bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for b in bytes {
        c ^= u32::from(*b);
        for _ in 0..8 {
            c = if c & 1 == 1 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}
