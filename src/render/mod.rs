//! Rasterised PNG pictures: axisymmetric profiles, validation plots and 3D meshes.
//!
//! Dependency-free apart from the `png` encoder: a small RGBA [`Canvas`] with
//! anti-aliased primitives, an embedded bitmap [`font`], colour maps, and three renderers:
//!
//! - [`profile::render_profile`]: the meridian profile in the unit container, coloured by
//!   the energy density u = 2H² + (e/2)((f·n)² − 1) (docs/conventions.md §1), as in the paper's
//!   Fig. 1b; [`profile::render_profiles_overlay`] compares several profiles.
//! - [`plot::Plot`]: xy line and marker plots with linear or logarithmic axes.
//! - [`mesh::render_mesh`]: a z-buffered, Lambert-shaded triangle mesh with an optional
//!   cut-away; [`mesh::render_mesh_panels`] puts a side view and a cut-away side by side.
//!
//! Every renderer returns a [`Canvas`]; [`Canvas::save_png`] writes it atomically. Empty or
//! unusable input never panics: it gives a picture carrying a short message.
//!
//! ```no_run
//! use flexovesicle::render::{render_profile, title_line, ProfileOptions, ProfilePoint};
//! // A meridian from the south pole to the north pole (here: a sphere of radius 0.8).
//! let samples = (0..=200)
//!     .map(|k| {
//!         let t = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / 200.0;
//!         ProfilePoint { rho: 0.8 * t.cos(), z: 0.8 * t.sin(), u: 2.0 / 0.64, contact: false }
//!     })
//!     .collect();
//! let opts = ProfileOptions {
//!     samples,
//!     title: title_line(0.64, 0.512, 0.0, 25.133),
//!     ..Default::default()
//! };
//! render_profile(&opts).save_png("/tmp/profile.png")?;
//! # Ok::<(), std::io::Error>(())
//! ```
//!
//! Sample pictures of every renderer (written to the temp directory):
//! `cargo test --release --lib render::samples -- --ignored`.

pub mod canvas;
pub mod colormap;
pub mod font;
pub mod mesh;
pub mod phase;
pub mod plot;
pub mod profile;
pub mod ticks;

pub use canvas::{Canvas, Color, DepthBuffer, HAlign, VAlign};
pub use colormap::{ColorBar, ColorMap};
pub use mesh::{render_mesh, render_mesh_panels, render_mesh_views, ClipPlane, MeshOptions, View};
pub use plot::{Plot, ReferenceLine, Scale, Series, SeriesStyle};
pub use profile::{
    render_profile, render_profiles_overlay, title_line, OverlayOptions, OverlayProfile,
    ProfileOptions, ProfilePoint,
};

/// Distinct, colour-blind-friendly series colours (Okabe–Ito order), cycled by index.
pub fn palette(i: usize) -> Color {
    const P: [Color; 8] = [
        Color::rgb(0, 114, 178),
        Color::rgb(213, 94, 0),
        Color::rgb(0, 158, 115),
        Color::rgb(204, 121, 167),
        Color::rgb(230, 159, 0),
        Color::rgb(86, 180, 233),
        Color::rgb(0, 0, 0),
        Color::rgb(150, 150, 30),
    ];
    P[i % P.len()]
}

#[cfg(test)]
mod samples {
    //! Writes sample pictures to the system temp directory for eyeballing:
    //! `cargo test --release --lib render::samples -- --ignored`.
    use super::profile::title_line;
    use super::*;

    fn out(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(name)
    }

    /// A stomatocyte-like meridian: an outer cap touching the wall over the lower part and an
    /// invagination from the north pole (parametrised by a smooth closed curve).
    fn invaginated_profile(n: usize) -> (Vec<ProfilePoint>, Vec<(f64, f64)>) {
        let mut pts = Vec::new();
        for k in 0..=n {
            let t = k as f64 / n as f64; // 0 south pole .. 1 inner pole
            let (rho, z, contact);
            if t < 0.55 {
                // Outer wall contact arc from the south pole up to polar angle 100°.
                let th = t / 0.55 * 100f64.to_radians();
                let r = if th < 70f64.to_radians() {
                    1.0
                } else {
                    1.0 - 0.02 * (th - 70f64.to_radians()).powi(2) * 40.0
                };
                rho = r * th.sin();
                z = -r * th.cos();
                contact = th < 70f64.to_radians();
            } else if t < 0.75 {
                // Neck turning inwards.
                let s = (t - 0.55) / 0.2;
                let (r0, z0) = (
                    (100f64.to_radians()).sin() * 0.93,
                    -(100f64.to_radians()).cos() * 0.93,
                );
                let ang = s * std::f64::consts::PI;
                rho = r0 - 0.15 * (1.0 - ang.cos()) + 0.0;
                z = z0 + 0.12 * ang.sin();
                contact = false;
            } else {
                // Inner bud hanging down from the neck to the inner pole.
                let s = (t - 0.75) / 0.25;
                let r0 = (100f64.to_radians()).sin() * 0.93 - 0.3;
                let z0 = -(100f64.to_radians()).cos() * 0.93;
                let ang = s * std::f64::consts::FRAC_PI_2;
                rho = r0 * ang.cos();
                z = z0 - 0.55 * ang.sin();
                contact = false;
            }
            let u = 2.0 + 6.0 * (1.0 - t).powi(2) * t * 4.0 + if contact { -1.0 } else { 0.0 };
            pts.push(ProfilePoint { rho, z, u, contact });
        }
        let det = pts
            .windows(2)
            .filter(|w| w[0].contact != w[1].contact)
            .map(|w| (w[0].rho, w[0].z))
            .collect();
        (pts, det)
    }

    #[test]
    #[ignore = "writes sample PNGs for visual inspection"]
    fn write_samples() {
        // 0. The font at scales 1–3.
        let mut c = Canvas::new(760, 330, Color::WHITE);
        let lines = [
            "0123456789 ABCDEFGHIJKLMNOPQRSTUVWXYZ",
            "abcdefghijklmnopqrstuvwxyz .,-+=()[]/:;^_%",
            "σ α ψ ρ κ π θ Δ ε λ μ − · × ± ≤ ≥ ° ² <>*!?'\"#|~ @",
        ];
        let mut y = 6.0;
        for s in 1..=3u32 {
            for l in &lines {
                c.draw_text(6.0, y, l, s, Color::BLACK);
                y += f64::from(font::GLYPH_H * s) + 4.0;
            }
        }
        c.save_png(out("flexo_font.png")).unwrap();

        // 1. A circle-ish profile (a sphere of radius 0.8, a bit off-centre).
        let samples: Vec<ProfilePoint> = (0..=300)
            .map(|k| {
                let t = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * f64::from(k) / 300.0;
                ProfilePoint {
                    rho: 0.8 * t.cos() * (1.0 + 0.1 * t.cos()),
                    z: -0.18 + 0.8 * t.sin(),
                    u: 3.1 + 1.2 * t.sin() * t.sin(),
                    contact: false,
                }
            })
            .collect();
        let c = render_profile(&ProfileOptions {
            samples,
            title: title_line(0.64, 0.51, 0.0, 25.133),
            ..Default::default()
        });
        c.save_png(out("flexo_profile_sphere.png")).unwrap();

        // 1b. A free prolate vesicle (no container: the view fits the shape).
        let samples: Vec<ProfilePoint> = (0..=300)
            .map(|k| {
                let t = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * f64::from(k) / 300.0;
                ProfilePoint {
                    rho: 0.45 * t.cos() * (1.0 - 0.35 * t.cos().powi(4)),
                    z: 0.9 * t.sin(),
                    u: -4.0 + 9.0 * t.sin().powi(2),
                    contact: false,
                }
            })
            .collect();
        let c = render_profile(&ProfileOptions {
            samples,
            container: false,
            colormap: ColorMap::Diverging,
            u_range: Some((-5.0, 5.0)),
            title: "free vesicle: v_red=0.71 e*a=-12.0".into(),
            size: 400,
            ..Default::default()
        });
        c.save_png(out("flexo_profile_free.png")).unwrap();

        // 2. An invagination in contact with the wall, with detachment points.
        let (samples, detachments) = invaginated_profile(600);
        let c = render_profile(&ProfileOptions {
            samples: samples.clone(),
            detachments: detachments.clone(),
            title: title_line(1.2, 0.8, 10.0, 45.123),
            ..Default::default()
        });
        c.save_png(out("flexo_profile_invagination.png")).unwrap();

        // 3. Overlay of several profiles.
        let mut profiles = Vec::new();
        for (i, e) in [0.0, 1.0, -1.0, 10.0, -10.0].iter().enumerate() {
            let stretch: f64 = 1.0 + 0.03 * e;
            let pts: Vec<ProfilePoint> = samples
                .iter()
                .map(|p| {
                    let (r, z) = (p.rho / stretch.sqrt(), p.z * stretch);
                    let n = (r * r + z * z).sqrt().max(1.0);
                    ProfilePoint {
                        rho: r / n,
                        z: z / n,
                        contact: p.contact && (r * r + z * z).sqrt() > 0.99,
                        ..*p
                    }
                })
                .collect();
            profiles.push(OverlayProfile {
                label: format!("e = {e}"),
                samples: pts,
                detachments: if i == 0 { detachments.clone() } else { vec![] },
            });
        }
        let c = render_profiles_overlay(
            &profiles,
            &OverlayOptions {
                title: "a=1.20 v=0.80: e = 0, ±1, ±10".into(),
                ..Default::default()
            },
        );
        c.save_png(out("flexo_profile_overlay.png")).unwrap();

        // 4. A log-log convergence plot.
        let h: Vec<f64> = (0..8).map(|k| 0.2 * 0.5f64.powi(k)).collect();
        let p = Plot::new("Taylor test of the bending gradient")
            .x_label("step h")
            .y_label("remainder |r(h)|")
            .log_log()
            .line_markers("first order", h.iter().map(|&x| (x, 0.8 * x)).collect())
            .line_markers(
                "second order",
                h.iter().map(|&x| (x, 0.3 * x * x)).collect(),
            )
            .markers(
                "third order",
                h.iter().map(|&x| (x, 0.5 * x * x * x)).collect(),
            )
            .reference("slope 2", (0.1, 1e-2), 2.0);
        p.render(800, 600)
            .save_png(out("flexo_plot_loglog.png"))
            .unwrap();
        let p = Plot::new("energy along the continuation in e")
            .x_label("e")
            .y_label("E")
            .line(
                "axisym",
                (0..=40)
                    .map(|k| {
                        let e = -10.0 + 0.5 * f64::from(k);
                        (e, 45.0 - 0.4 * e - 0.02 * e * e)
                    })
                    .collect(),
            )
            .markers(
                "fem",
                (0..=8)
                    .map(|k| {
                        let e = -10.0 + 2.5 * f64::from(k);
                        (e, 45.1 - 0.4 * e - 0.021 * e * e)
                    })
                    .collect(),
            );
        p.render(640, 480)
            .save_png(out("flexo_plot_linear.png"))
            .unwrap();

        // 5. Meshes: the icosahedron, and a dimpled sphere side view + cut-away.
        let (v, f) = mesh::tests::icosahedron();
        let vals: Vec<f64> = v.iter().map(|p| p[2]).collect();
        let mut o = MeshOptions::new(&v, &f);
        o.values = Some(&vals);
        o.value_label = "z".into();
        o.view_from = [1.0, -1.6, 0.6];
        o.title = "icosahedron, coloured by z".into();
        o.smooth = false;
        render_mesh(&o)
            .save_png(out("flexo_mesh_icosahedron.png"))
            .unwrap();

        let (v, f) = mesh::tests::icosphere(5);
        let v: Vec<[f64; 3]> = v
            .iter()
            .map(|p| {
                let th = p[2].clamp(-1.0, 1.0).acos();
                let r = 0.95 - 0.75 * (-(th / 0.75).powi(2)).exp();
                [p[0] * r, p[1] * r, p[2] * r]
            })
            .collect();
        let vals: Vec<f64> = v
            .iter()
            .map(|p| {
                2.0 + 0.6 * (1.0 - p[2])
                    + 3.0 * (-((p[0] * p[0] + p[1] * p[1]) / 0.1)).exp() * p[2].max(0.0)
            })
            .collect();
        let mut o = MeshOptions::new(&v, &f);
        o.values = Some(&vals);
        o.container = true;
        o.extent = Some(1.08);
        o.view_from = [0.0, -1.0, 0.35];
        o.title = "a=1.20 v=0.80 e=-10.0 (fem)".into();
        render_mesh_panels(&o, ClipPlane::facing(o.view_from))
            .save_png(out("flexo_mesh_panels.png"))
            .unwrap();
    }
}
