//! Inertia: a body's `<inertial>`, or its primitive geoms' (sphere, capsule, cylinder, ellipsoid,
//! box) as MuJoCo computes it.

use super::orientation::z_to;
use super::*;

impl<'e> Builder<'e> {
    /// Mass, centre of mass and inertia about it (body-frame axes) of a body: its `<inertial>`,
    /// or its geoms as `inertiafromgeom` says.
    pub(super) fn inertia(
        &mut self,
        b: &'e El,
        childclass: Option<&'e str>,
        el: &str,
    ) -> Result<(f64, Vector3<f64>, Matrix3<f64>)> {
        let inertials: Vec<&El> = b.elements("inertial").collect();
        if inertials.len() > 1 {
            return Err(self.err(inertials[1].at, format!("{el} <inertial>"), "more than one <inertial>", "keep one"));
        }
        let geoms = match (self.from_geom, inertials.first()) {
            (FromGeom::True, _) | (FromGeom::Auto, None) => true,
            (FromGeom::False, None) => return Ok((0.0, Vector3::zeros(), Matrix3::zeros())),
            (_, Some(_)) => false,
        };
        if !geoms {
            let i = inertials[0];
            let iel = format!("{el} <inertial>");
            let own = Item { el: i, class: "main" };
            let need = |name: &str| {
                i.attr(name).ok_or_else(|| {
                    self.err(
                        i.at,
                        iel.clone(),
                        format!("<inertial> has no {name} attribute"),
                        "an <inertial> needs pos, mass and diaginertia (or fullinertia)",
                    )
                })
            };
            let pos = Vector3::from_column_slice(&self.numbers(need("pos")?, &iel, 3)?);
            let mass = self.number(need("mass")?, &iel)?;
            let inertia = match (i.attr("diaginertia"), i.attr("fullinertia")) {
                (Some(d), None) => {
                    let v = self.numbers(d, &iel, 3)?;
                    let r = self.orientation(own, &iel)?;
                    r * Matrix3::from_diagonal(&Vector3::new(v[0], v[1], v[2])) * r.transpose()
                }
                (None, Some(f)) => {
                    if let Some(o) = ["quat", "axisangle", "euler", "xyaxes", "zaxis"].iter().find_map(|n| i.attr(n)) {
                        return Err(self.err(o.at, iel, format!("{} together with fullinertia", o.name), "fullinertia is in the body frame: remove the orientation"));
                    }
                    let v = self.numbers(f, &iel, 6)?;
                    Matrix3::new(v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2])
                }
                (Some(_), Some(f)) => return Err(self.err(f.at, iel, "both diaginertia and fullinertia", "give one of them")),
                (None, None) => return Err(self.err(i.at, iel, "<inertial> has neither diaginertia nor fullinertia", "give diaginertia=\"ixx iyy izz\" (principal, in the quat frame) or fullinertia=\"ixx iyy izz ixy ixz iyz\"")),
            };
            return Ok((mass, pos, inertia));
        }
        let mut parts = Vec::new();
        self.geoms(b, childclass, Pose::identity(), el, &mut parts)?;
        let mass: f64 = parts.iter().map(|p| p.0).sum();
        if mass <= 0.0 {
            return Ok((0.0, Vector3::zeros(), Matrix3::zeros()));
        }
        let com = parts.iter().fold(Vector3::zeros(), |a, p| a + p.1 * p.0) / mass;
        let inertia = parts.iter().fold(Matrix3::zeros(), |a, (m, c, i)| {
            let d = c - com;
            a + i + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * *m
        });
        Ok((mass, com, inertia))
    }

    /// The geoms of a body (inside its frames too): (mass, centre, inertia about the centre in
    /// body axes).
    pub(super) fn geoms(
        &mut self,
        parent: &'e El,
        childclass: Option<&'e str>,
        frame: Pose,
        el: &str,
        out: &mut Vec<(f64, Vector3<f64>, Matrix3<f64>)>,
    ) -> Result<()> {
        for g in &parent.children {
            if g.tag == "frame" {
                let item = self.item(g, childclass)?;
                let pos = self.vector(item, "pos", "<frame>", Vector3::zeros())?;
                let rot = self.orientation(item, "<frame>")?;
                let inner = g.value("childclass").or(childclass);
                self.geoms(g, inner, frame.then(&Pose::new(rot, pos)), el, out)?;
                continue;
            }
            if g.tag != "geom" {
                continue;
            }
            let item = self.item(g, childclass)?;
            let gel = match g.value("name") {
                Some(n) => format!("{el} <geom name=\"{n}\">"),
                None => format!("{el} <geom>"),
            };
            let group = match self.get(item, "group") {
                Some(a) => self.number(a, &gel)? as i64,
                None => 0,
            };
            if group < self.groups.0 || group > self.groups.1 {
                continue;
            }
            let kind = self.get(item, "type").map_or("sphere", |a| a.value.as_str());
            let mass_attr = self.get(item, "mass");
            let density = self.scalar(item, "density", &gel, 1000.0)?;
            let explicit_mass = match mass_attr {
                Some(a) => Some(self.number(a, &gel)?),
                None => None,
            };
            if explicit_mass == Some(0.0) || (explicit_mass.is_none() && density == 0.0) {
                continue;
            }
            if let Some(s) = self.get(item, "shellinertia") {
                if s.value == "true" {
                    return Err(self.err(
                        s.at,
                        gel,
                        "shellinertia is not supported",
                        "give the body an <inertial> instead",
                    ));
                }
            }
            let fromto = match self.get(item, "fromto") {
                Some(a) => Some(self.numbers(a, &gel, 6)?),
                None => None,
            };
            let size_attr = self.get(item, "size");
            let size = match size_attr {
                Some(a) => self.numbers_any(a, &gel)?,
                None => Vec::new(),
            };
            let need = match (kind, fromto.is_some()) {
                ("sphere", _) => 1,
                ("capsule" | "cylinder", true) => 1,
                ("capsule" | "cylinder", false) => 2,
                ("box" | "ellipsoid", true) => 2,
                ("box" | "ellipsoid", false) => 3,
                ("mesh" | "plane" | "hfield" | "sdf", _) => {
                    let at = self.get(item, "type").map_or(g.at, |a| a.at);
                    return Err(self.err(at, gel, format!("the body's inertia would come from its geoms, and a {kind} geom's inertia is not computed here"), "give the body an <inertial pos=\"..\" mass=\"..\" diaginertia=\"..\"/> (MuJoCo's compiled model, mj_saveLastXML, has it), or mass=\"0\" on this geom if it is visual only"));
                }
                (other, _) => {
                    let at = self.get(item, "type").map_or(g.at, |a| a.at);
                    return Err(self.err(
                        at,
                        gel,
                        format!("unknown geom type \"{other}\""),
                        "use sphere, capsule, cylinder, ellipsoid, box or mesh",
                    ));
                }
            };
            if size.len() < need {
                let at = size_attr.map_or(g.at, |a| a.at);
                return Err(self.err(
                    at,
                    gel,
                    format!(
                        "a {kind} geom needs {need} size number{} here, found {}",
                        if need == 1 { "" } else { "s" },
                        size.len()
                    ),
                    "give its size (half-sizes and radii in m, as MuJoCo's size attribute)",
                ));
            }
            if let Some(bad) = size.iter().take(need).find(|s| **s <= 0.0) {
                let at = size_attr.map_or(g.at, |a| a.at);
                return Err(self.err(at, gel, format!("size {bad} is not positive"), "give positive sizes"));
            }
            let (pose, s) = match &fromto {
                Some(v) => {
                    let a = Vector3::new(v[0], v[1], v[2]);
                    let b = Vector3::new(v[3], v[4], v[5]);
                    let d = b - a;
                    if d.norm() < 1e-12 {
                        let at = self.get(item, "fromto").map_or(g.at, |a| a.at);
                        return Err(self.err(at, gel, "fromto has two equal ends", "give two different points"));
                    }
                    let half = d.norm() / 2.0;
                    let s = match kind {
                        "capsule" | "cylinder" => [size[0], half, 0.0],
                        "sphere" => [size[0], 0.0, 0.0],
                        _ => [size[0], size[1], half],
                    };
                    (Pose::new(z_to(&d), (a + b) / 2.0), s)
                }
                None => {
                    let pos = self.vector(item, "pos", &gel, Vector3::zeros())?;
                    let rot = self.orientation(item, &gel)?;
                    let s = [size[0], size.get(1).copied().unwrap_or(0.0), size.get(2).copied().unwrap_or(0.0)];
                    (Pose::new(rot, pos), s)
                }
            };
            let (volume, unit) = primitive(kind, s);
            let mass = explicit_mass.unwrap_or(density * volume);
            if mass < 0.0 {
                return Err(self.err(g.at, gel, format!("negative mass {mass} kg"), "give mass or density >= 0"));
            }
            let pose = frame.then(&pose);
            let i_local = Matrix3::from_diagonal(&(unit * mass));
            out.push((mass, pose.p, pose.r * i_local * pose.r.transpose()));
        }
        Ok(())
    }
}

/// Volume and principal inertia per unit mass (about the centre, geom axes) of a primitive
/// geom with MuJoCo's sizes: sphere r; capsule and cylinder r, half-length; ellipsoid radii; box
/// half-sizes. A capsule is a cylinder plus two hemispheres, each hemisphere's inertia moved from
/// its own centre of mass (3r/8 from its flat face) to the capsule's centre.
pub(super) fn primitive(kind: &str, s: [f64; 3]) -> (f64, Vector3<f64>) {
    match kind {
        "sphere" => {
            let r = s[0];
            (4.0 / 3.0 * PI * r.powi(3), Vector3::repeat(0.4 * r * r))
        }
        "capsule" => {
            let (r, h) = (s[0], 2.0 * s[1]);
            let vc = PI * r * r * h;
            let vs = 4.0 / 3.0 * PI * r.powi(3);
            let v = vc + vs;
            let (fc, fs) = (vc / v, vs / v);
            let axial = fc * r * r / 2.0 + fs * 0.4 * r * r;
            let hemi = 0.4 * r * r - (3.0 * r / 8.0).powi(2) + (h / 2.0 + 3.0 * r / 8.0).powi(2);
            let side = fc * (3.0 * r * r + h * h) / 12.0 + fs * hemi;
            (v, Vector3::new(side, side, axial))
        }
        "cylinder" => {
            let (r, h) = (s[0], 2.0 * s[1]);
            let side = (3.0 * r * r + h * h) / 12.0;
            (PI * r * r * h, Vector3::new(side, side, r * r / 2.0))
        }
        "ellipsoid" => {
            let (a, b, c) = (s[0], s[1], s[2]);
            (4.0 / 3.0 * PI * a * b * c, Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b) / 5.0)
        }
        _ => {
            let (a, b, c) = (s[0], s[1], s[2]);
            (8.0 * a * b * c, Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b) / 3.0)
        }
    }
}
