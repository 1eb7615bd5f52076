//! The sensor's calibration as the Net F/T reports it on its web server
//! (`/netftapi2.xml`): counts per force unit (`<cfgcpf>`), counts per torque unit
//! (`<cfgcpt>`), and the units (`<scfgfu>`, `<scfgtu>`). A record's counts divided by these
//! are the reading in the device's units; [`Calibration::wrench`] gives newtons and
//! newton-metres. The values differ between sensors and calibrations, so they are read
//! from the device, never assumed.

use crate::error::{NetFtError, Result};

/// The page the calibration is read from.
pub const PATH: &str = "/netftapi2.xml";

/// A force unit the Net F/T reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceUnit {
    /// Newtons.
    Newton,
    /// Pounds-force.
    PoundForce,
    /// Kilonewtons.
    KiloNewton,
    /// Kilopounds-force.
    KiloPoundForce,
    /// Kilograms-force.
    KilogramForce,
}

impl ForceUnit {
    /// The unit of the page's text (`N`, `lbf`, `kN`, `klbf`, `kgf`).
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s.trim() {
            "N" => ForceUnit::Newton,
            "lbf" => ForceUnit::PoundForce,
            "kN" => ForceUnit::KiloNewton,
            "klbf" => ForceUnit::KiloPoundForce,
            "kgf" => ForceUnit::KilogramForce,
            _ => return None,
        })
    }

    /// The unit's text on the page.
    pub fn name(self) -> &'static str {
        match self {
            ForceUnit::Newton => "N",
            ForceUnit::PoundForce => "lbf",
            ForceUnit::KiloNewton => "kN",
            ForceUnit::KiloPoundForce => "klbf",
            ForceUnit::KilogramForce => "kgf",
        }
    }

    /// Newtons per unit.
    pub fn newtons(self) -> f64 {
        match self {
            ForceUnit::Newton => 1.0,
            ForceUnit::PoundForce => 4.448_221_615_260_5,
            ForceUnit::KiloNewton => 1e3,
            ForceUnit::KiloPoundForce => 4_448.221_615_260_5,
            ForceUnit::KilogramForce => 9.806_65,
        }
    }
}

/// A torque unit the Net F/T reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TorqueUnit {
    /// Newton-metres (`Nm` or `N-m`).
    NewtonMetre,
    /// Newton-millimetres.
    NewtonMillimetre,
    /// Pound-force inches.
    PoundForceInch,
    /// Pound-force feet.
    PoundForceFoot,
    /// Kilogram-force centimetres.
    KilogramForceCentimetre,
    /// Kilonewton-metres.
    KiloNewtonMetre,
}

impl TorqueUnit {
    /// The unit of the page's text.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s.trim() {
            "Nm" | "N-m" => TorqueUnit::NewtonMetre,
            "Nmm" | "N-mm" => TorqueUnit::NewtonMillimetre,
            "lbf-in" | "lbfin" => TorqueUnit::PoundForceInch,
            "lbf-ft" | "lbfft" => TorqueUnit::PoundForceFoot,
            "kgf-cm" | "kgfcm" => TorqueUnit::KilogramForceCentimetre,
            "kN-m" | "kNm" => TorqueUnit::KiloNewtonMetre,
            _ => return None,
        })
    }

    /// The unit's text on the page.
    pub fn name(self) -> &'static str {
        match self {
            TorqueUnit::NewtonMetre => "Nm",
            TorqueUnit::NewtonMillimetre => "Nmm",
            TorqueUnit::PoundForceInch => "lbf-in",
            TorqueUnit::PoundForceFoot => "lbf-ft",
            TorqueUnit::KilogramForceCentimetre => "kgf-cm",
            TorqueUnit::KiloNewtonMetre => "kN-m",
        }
    }

    /// Newton-metres per unit.
    pub fn newton_metres(self) -> f64 {
        match self {
            TorqueUnit::NewtonMetre => 1.0,
            TorqueUnit::NewtonMillimetre => 1e-3,
            TorqueUnit::PoundForceInch => 0.112_984_829_027_616_7,
            TorqueUnit::PoundForceFoot => 1.355_817_948_331_400_4,
            TorqueUnit::KilogramForceCentimetre => 0.098_066_5,
            TorqueUnit::KiloNewtonMetre => 1e3,
        }
    }
}

/// The device's calibration: how counts become force and torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// Counts per force unit.
    pub counts_per_force: f64,
    /// Counts per torque unit.
    pub counts_per_torque: f64,
    /// The force unit.
    pub force_unit: ForceUnit,
    /// The torque unit.
    pub torque_unit: TorqueUnit,
}

/// The text between `<tag>` and `</tag>` in `xml`.
fn element<'a>(xml: &'a str, tag: &'static str) -> Result<&'a str> {
    let open = format!("<{tag}>");
    let close = format!("</{tag}>");
    let missing = || NetFtError::Calibration {
        tag,
        reason: "missing".into(),
    };
    let start = xml.find(&open).ok_or_else(missing)? + open.len();
    let len = xml[start..].find(&close).ok_or_else(missing)?;
    Ok(xml[start..start + len].trim())
}

impl Calibration {
    /// The calibration on the page `xml` (`/netftapi2.xml`).
    ///
    /// # Errors
    /// [`NetFtError::Calibration`] naming the tag that is missing, not a positive finite
    /// number, or an unknown unit.
    pub fn from_xml(xml: &str) -> Result<Self> {
        let counts = |tag| -> Result<f64> {
            let text = element(xml, tag)?;
            text.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v > 0.0)
                .ok_or_else(|| NetFtError::Calibration {
                    tag,
                    reason: format!("`{text}` is not a positive number of counts"),
                })
        };
        let unit = |tag| element(xml, tag);
        let fu = unit("scfgfu")?;
        let tu = unit("scfgtu")?;
        Ok(Self {
            counts_per_force: counts("cfgcpf")?,
            counts_per_torque: counts("cfgcpt")?,
            force_unit: ForceUnit::parse(fu).ok_or_else(|| NetFtError::Calibration {
                tag: "scfgfu",
                reason: format!("`{fu}` is not a force unit the Net F/T reports"),
            })?,
            torque_unit: TorqueUnit::parse(tu).ok_or_else(|| NetFtError::Calibration {
                tag: "scfgtu",
                reason: format!("`{tu}` is not a torque unit the Net F/T reports"),
            })?,
        })
    }

    /// The page a Net F/T serves with this calibration (the tags read above, and the
    /// configuration's name).
    pub fn to_xml(&self) -> String {
        format!(
            "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<netft>\n<cfgnam>msp simulated sensor</cfgnam>\n\
             <cfgcpf>{}</cfgcpf>\n<cfgcpt>{}</cfgcpt>\n<scfgfu>{}</scfgfu>\n<scfgtu>{}</scfgtu>\n</netft>\n",
            self.counts_per_force,
            self.counts_per_torque,
            self.force_unit.name(),
            self.torque_unit.name()
        )
    }

    /// A record's counts as force, N, and torque, N m.
    pub fn wrench(&self, counts: &[i32; 6]) -> [f64; 6] {
        let f = self.force_unit.newtons() / self.counts_per_force;
        let t = self.torque_unit.newton_metres() / self.counts_per_torque;
        let mut w = [0.0; 6];
        for (i, (out, c)) in w.iter_mut().zip(counts).enumerate() {
            *out = f64::from(*c) * if i < 3 { f } else { t };
        }
        w
    }

    /// A wrench (N, N m) as the counts a sensor of this calibration sends, rounded and
    /// held to the range of `i32` (a saturated sensor).
    pub fn counts(&self, wrench: &[f64; 6]) -> [i32; 6] {
        let f = self.counts_per_force / self.force_unit.newtons();
        let t = self.counts_per_torque / self.torque_unit.newton_metres();
        let mut c = [0i32; 6];
        for (i, (out, w)) in c.iter_mut().zip(wrench).enumerate() {
            let v = (w * if i < 3 { f } else { t }).round();
            // `as` saturates at the range's ends and maps NaN to 0.
            *out = v as i32;
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mini45() -> Calibration {
        Calibration {
            counts_per_force: 1_000_000.0,
            counts_per_torque: 1_000_000.0,
            force_unit: ForceUnit::Newton,
            torque_unit: TorqueUnit::NewtonMetre,
        }
    }

    #[test]
    fn the_page_s_calibration_reads_back_and_converts_counts() {
        let c = mini45();
        assert_eq!(Calibration::from_xml(&c.to_xml()).unwrap(), c);
        let w = c.wrench(&[1_500_000, -2_000_000, 0, 250_000, 0, -1]);
        assert_eq!(w, [1.5, -2.0, 0.0, 0.25, 0.0, -1e-6]);
        assert_eq!(c.counts(&w), [1_500_000, -2_000_000, 0, 250_000, 0, -1]);
        // In pounds-force and pound-force inches, 1 lbf is 4.448 N.
        let lb = Calibration {
            counts_per_force: 1000.0,
            counts_per_torque: 1000.0,
            force_unit: ForceUnit::PoundForce,
            torque_unit: TorqueUnit::PoundForceInch,
        };
        let w = lb.wrench(&[1000, 0, 0, 1000, 0, 0]);
        assert!((w[0] - 4.448_221_615_260_5).abs() < 1e-12);
        assert!((w[3] - 0.112_984_829_027_616_7).abs() < 1e-15);
        // A saturated sensor and a NaN do not wrap.
        assert_eq!(
            c.counts(&[1e9, -1e9, f64::NAN, 0.0, 0.0, 0.0])[..3],
            [i32::MAX, i32::MIN, 0]
        );
    }

    #[test]
    fn a_missing_or_bad_value_is_named_by_its_tag() {
        let good = mini45().to_xml();
        for (page, tag) in [
            (good.replace("<cfgcpf>1000000</cfgcpf>", ""), "cfgcpf"),
            (
                good.replace("<cfgcpt>1000000</cfgcpt>", "<cfgcpt>0</cfgcpt>"),
                "cfgcpt",
            ),
            (
                good.replace("<cfgcpf>1000000</cfgcpf>", "<cfgcpf>lots</cfgcpf>"),
                "cfgcpf",
            ),
            (
                good.replace("<scfgfu>N</scfgfu>", "<scfgfu>furlongs</scfgfu>"),
                "scfgfu",
            ),
            (good.replace("</scfgtu>", ""), "scfgtu"),
        ] {
            let e = Calibration::from_xml(&page).unwrap_err();
            assert!(
                matches!(&e, NetFtError::Calibration { tag: t, .. } if *t == tag),
                "{e}"
            );
        }
        assert!(Calibration::from_xml("").is_err());
    }
}
