//! MTL libraries: reading them as tobj meets `mtllib`, parsing `newmtl` blocks, and mapping
//! each onto a Phong [`Material`] by the table in the [`mesh`](super) module documentation.

use std::path::Path;

use glam::Vec3;

use super::check::{rest_of, words, Statement};
use super::DEFAULT_MATERIAL;
use crate::scene::Material;
use crate::{Error, Result};

/// The MTL libraries of one OBJ file, filled as tobj meets its `mtllib` statements.
pub(super) struct MtlLibraries<'a> {
    pub(super) obj: &'a Path,
    pub(super) dir: &'a Path,
    pub(super) materials: Vec<Material>,
    pub(super) names: Vec<String>,
    pub(super) warnings: Vec<String>,
    /// `names.len()` after each `mtllib`.
    pub(super) loaded: Vec<usize>,
    /// The first malformed library, reported once tobj is done.
    pub(super) error: Option<Error>,
}

impl MtlLibraries<'_> {
    /// Index of the material for triangles without one: the library's `default`, or a new one.
    pub(super) fn default_material(&mut self) -> usize {
        if let Some(i) = self.names.iter().rposition(|n| n == DEFAULT_MATERIAL) {
            return i;
        }
        self.names.push(DEFAULT_MATERIAL.to_owned());
        self.materials.push(Material::default());
        self.names.len() - 1
    }

    /// tobj's material loader: reads the library, and hands tobj the new materials' names, which
    /// it numbers after those of earlier libraries, as `names` does.
    pub(super) fn add(&mut self, name: &Path) -> tobj::MTLLoadResult {
        let first = self.names.len();
        if self.error.is_none() {
            if let Err(error) = self.read(&name.to_string_lossy()) {
                self.error = Some(error);
            }
        }
        self.loaded.push(self.names.len());
        let names = &self.names[first..];
        let materials = names
            .iter()
            .map(|name| tobj::Material {
                name: name.clone(),
                ..Default::default()
            })
            .collect();
        // A repeated name resolves to its last definition, as in tobj.
        let index = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i))
            .collect();
        Ok((materials, index))
    }

    fn read(&mut self, name: &str) -> Result<()> {
        if name.is_empty() {
            let obj = self.obj.display();
            self.warnings.push(format!("{obj}: `mtllib` names no file"));
            return Ok(());
        }
        let path = self.dir.join(name);
        match std::fs::read(&path) {
            Ok(bytes) => {
                let text = String::from_utf8_lossy(&bytes);
                for (name, material) in parse_mtl(&text, &path, &mut self.warnings)? {
                    self.names.push(name);
                    self.materials.push(material);
                }
            }
            // `mtllib a.mtl b.mtl` names two libraries, but tobj passes the rest of the line as
            // one name, since a file name may contain spaces.
            Err(_) if name.split_whitespace().nth(1).is_some() => {
                for part in name.split_whitespace() {
                    self.read(part)?;
                }
            }
            Err(e) => self.warnings.push(format!(
                "{}: cannot read material library {} ({e}); continuing without it",
                self.obj.display(),
                path.display()
            )),
        }
        Ok(())
    }
}

/// One `newmtl` block as written.
#[derive(Default)]
struct MtlRecord {
    ka: Option<Vec3>,
    kd: Option<Vec3>,
    ks: Option<Vec3>,
    tf: Option<Vec3>,
    ns: Option<f32>,
    ni: Option<f32>,
    d: Option<f32>,
    tr: Option<f32>,
    illum: Option<u32>,
}

impl MtlRecord {
    /// The Phong material, by the table in the [`mesh`](super) module documentation.
    fn phong(&self) -> Material {
        let mut m = Material::default();
        let illum = self.illum.unwrap_or(2);
        if let Some(kd) = self.kd {
            m.diffuse = 1.0;
            m.color = kd;
        }
        if let Some(ka) = self.ka {
            m.ambient = ka.max_element();
        }
        m.specular = 0.0;
        if let Some(ks) = self.ks.filter(|&ks| ks != Vec3::ZERO && illum >= 2) {
            m.specular = 1.0;
            m.specular_color = ks;
        }
        if let Some(ns) = self.ns {
            m.shininess = ns;
        }
        if let Some(ni) = self.ni {
            m.ior = ni;
        }
        if let Some(tf) = self.tf {
            m.transmission_color = tf;
        }
        m.reflectivity = match illum {
            3..=9 => self.ks.map_or(0.5, |ks| ks.max_element().min(1.0)),
            _ => 0.0,
        };
        let dissolve = self.d.or(self.tr.map(|tr| 1.0 - tr));
        m.transmissivity = match (dissolve, illum) {
            (Some(d), _) => 1.0 - d,
            (None, 4 | 6 | 7 | 9) => 0.9,
            (None, _) => 0.0,
        };
        m
    }
}

/// Parses an MTL library into named Phong materials, in file order.
fn parse_mtl(
    text: &str,
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<(String, Material)>> {
    let mut materials = Vec::new();
    let mut current: Option<(String, MtlRecord)> = None;
    let unit = |x: f32| (0.0..=1.0).contains(&x);
    for (i, line) in text
        .strip_prefix('\u{feff}')
        .unwrap_or(text)
        .lines()
        .enumerate()
    {
        let mut words = words(line);
        let Some((offset, keyword)) = words.next() else {
            continue;
        };
        if keyword.starts_with('#') {
            continue;
        }
        let st = Statement {
            path,
            number: i + 1,
            line,
            keyword,
            offset,
        };
        if keyword == "newmtl" {
            let name = rest_of(line, keyword);
            if name.is_empty() {
                return Err(st.error(offset, "missing material name"));
            }
            materials.extend(current.take().map(|(name, m)| (name, m.phong())));
            current = Some((name.to_owned(), MtlRecord::default()));
            continue;
        }
        // Statements before the first `newmtl` belong to no material.
        let Some((name, m)) = current.as_mut() else {
            continue;
        };
        let values: Vec<_> = words.take_while(|(_, w)| !w.starts_with('#')).collect();
        match keyword {
            "Ka" => m.ka = Some(mtl_colour(&st, &values)?),
            "Kd" => m.kd = Some(mtl_colour(&st, &values)?),
            "Ks" => m.ks = Some(mtl_colour(&st, &values)?),
            "Tf" => m.tf = Some(mtl_colour(&st, &values)?),
            "Ns" => m.ns = Some(mtl_scalar(&st, &values, ">= 0", |x| x >= 0.0)?),
            "Ni" => {
                let ni = mtl_scalar(&st, &values, "finite", |_| true)?;
                if ni <= 0.0 {
                    warnings.push(format!(
                        "{}:{}: material {name}: Ni {ni} is not an index of refraction; using 1",
                        path.display(),
                        st.number
                    ));
                }
                m.ni = Some(if ni > 0.0 { ni } else { 1.0 });
            }
            "d" => {
                let values = match values.as_slice() {
                    [(_, "-halo"), rest @ ..] => rest,
                    all => all,
                };
                m.d = Some(mtl_scalar(&st, values, "in [0, 1]", unit)?);
            }
            "Tr" => m.tr = Some(mtl_scalar(&st, &values, "in [0, 1]", unit)?),
            "illum" => {
                let [(offset, word)] = values[..] else {
                    let msg = format!("expected 1 number, got {}", values.len());
                    return Err(st.error(st.offset, msg));
                };
                let illum = word.parse().ok().filter(|&n: &u32| n <= 10);
                let msg = format!("must be an integer from 0 to 10, got \"{word}\"");
                m.illum = Some(illum.ok_or_else(|| st.error(offset, msg))?);
            }
            _ => {}
        }
    }
    materials.extend(current.map(|(name, m)| (name, m.phong())));
    Ok(materials)
}

/// An MTL colour: `r g b`, or one number for grey; components finite and >= 0.
fn mtl_colour(st: &Statement, values: &[(usize, &str)]) -> Result<Vec3> {
    let component = |word: (usize, &str)| {
        let x = st.finite(word)?;
        if x < 0.0 {
            return Err(st.error(word.0, format_args!("must be >= 0, got {x}")));
        }
        Ok(x)
    };
    match *values {
        [grey] => Ok(Vec3::splat(component(grey)?)),
        [r, g, b] => Ok(Vec3::new(component(r)?, component(g)?, component(b)?)),
        _ => {
            let msg = format!("expected 1 or 3 numbers, got {}", values.len());
            Err(st.error(st.offset, msg))
        }
    }
}

/// One finite MTL number that must satisfy `ok`, described by `rule`.
fn mtl_scalar(
    st: &Statement,
    values: &[(usize, &str)],
    rule: &str,
    ok: impl Fn(f32) -> bool,
) -> Result<f32> {
    let [word] = *values else {
        let msg = format!("expected 1 number, got {}", values.len());
        return Err(st.error(st.offset, msg));
    };
    let x = st.finite(word)?;
    if !ok(x) {
        return Err(st.error(word.0, format_args!("must be {rule}, got {x}")));
    }
    Ok(x)
}
