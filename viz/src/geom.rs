//! MuJoCo geometry as plain data: the static shapes of a model and the per-step world poses of
//! its geoms, and how each shape becomes a rerun archetype.

use mujoco_rs::prelude::{MjModel, MjtGeomBase, MjtObjBase};
use rerun::{Boxes3D, Capsules3D, Color, Cylinders3D, Ellipsoids3D, FillMode, Quaternion};

/// Half-extent used for an infinite MuJoCo plane (`size` 0): a 20 m × 20 m floor.
pub const INFINITE_PLANE_HALF_SIZE: f64 = 10.0;
/// Half-thickness of the slab that stands in for a plane (its top face is the plane).
pub const PLANE_HALF_THICKNESS: f64 = 0.005;

/// MuJoCo geom types this crate draws (`mjtGeom`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeomKind {
    Plane,
    Box,
    Capsule,
    Sphere,
    Cylinder,
    Ellipsoid,
    HeightField,
    /// Meshes, SDFs and anything else: logged with their pose but no shape.
    Other,
}

impl GeomKind {
    pub fn from_mujoco(kind: MjtGeomBase) -> Self {
        match kind {
            MjtGeomBase::mjGEOM_PLANE => Self::Plane,
            MjtGeomBase::mjGEOM_BOX => Self::Box,
            MjtGeomBase::mjGEOM_CAPSULE => Self::Capsule,
            MjtGeomBase::mjGEOM_SPHERE => Self::Sphere,
            MjtGeomBase::mjGEOM_CYLINDER => Self::Cylinder,
            MjtGeomBase::mjGEOM_ELLIPSOID => Self::Ellipsoid,
            MjtGeomBase::mjGEOM_HFIELD => Self::HeightField,
            _ => Self::Other,
        }
    }

    /// Lower-case name, used for unnamed geoms.
    pub fn label(self) -> &'static str {
        match self {
            Self::Plane => "plane",
            Self::Box => "box",
            Self::Capsule => "capsule",
            Self::Sphere => "sphere",
            Self::Cylinder => "cylinder",
            Self::Ellipsoid => "ellipsoid",
            Self::HeightField => "hfield",
            Self::Other => "other",
        }
    }
}

/// One geom's static description, in MuJoCo's conventions (`geom_size`).
///
/// `size` per kind: box = half-sizes; capsule and cylinder = `[radius, half-length, _]`;
/// sphere = `[radius, _, _]`; ellipsoid = radii; plane = `[half-x, half-y, _]` (0 = infinite);
/// height field = the hfield's `[half-x, half-y, z_top]` (from `hfield_size`).
#[derive(Debug, Clone, PartialEq)]
pub struct GeomShape {
    pub name: String,
    pub kind: GeomKind,
    pub size: [f64; 3],
    pub rgba: [f32; 4],
    /// A height field's terrain: `(nrow, ncol, elevations in [0, 1] row-major)`.
    pub terrain: Option<(usize, usize, Vec<f32>)>,
}

/// World-frame poses of every geom at one control step (MuJoCo `geom_xpos` / `geom_xmat`,
/// the rotation matrix row-major): the tasks crate's type, so recorded episodes need no copy.
pub use tasks::mujoco_env::GeomPoses as GeomFrame;

/// The static shapes of all geoms of `model`, in geom id order. Unnamed geoms are named after
/// their kind; a geom with a material takes the material's colour (as MuJoCo draws it).
pub fn geom_shapes(model: &MjModel) -> Vec<GeomShape> {
    let types = model.geom_type();
    let sizes = model.geom_size();
    let rgbas = model.geom_rgba();
    let matids = model.geom_matid();
    let dataids = model.geom_dataid();
    let mat_rgba = model.mat_rgba();
    let hfield_size = model.hfield_size();
    (0..types.len())
        .map(|i| {
            let kind = GeomKind::from_mujoco(types[i]);
            let name = match model.id_to_name(MjtObjBase::mjOBJ_GEOM, i) {
                Some(n) if !n.is_empty() => n.to_owned(),
                _ => kind.label().to_owned(),
            };
            let size = match (kind, usize::try_from(dataids[i]).ok().and_then(|d| hfield_size.get(d))) {
                (GeomKind::HeightField, Some(h)) => [h[0], h[1], h[2]],
                _ => sizes[i],
            };
            let rgba = match usize::try_from(matids[i]).ok().and_then(|m| mat_rgba.get(m)) {
                Some(c) => *c,
                None => rgbas[i],
            };
            let terrain =
                (kind == GeomKind::HeightField).then(|| usize::try_from(dataids[i]).ok()).flatten().map(|h| {
                    let (nrow, ncol) = (model.hfield_nrow()[h] as usize, model.hfield_ncol()[h] as usize);
                    let adr = model.hfield_adr()[h] as usize;
                    (nrow, ncol, model.hfield_data()[adr..adr + nrow * ncol].to_vec())
                });
            GeomShape { name, kind, size, rgba, terrain }
        })
        .collect()
}

/// The geom poses of `data` now (after `mj_step`/`mj_forward`).
pub use tasks::mujoco_env::geom_poses as geom_frame;

/// The entity name of geom `index`: `geom_<index>_<name>`, the name reduced to `[A-Za-z0-9_-]`
/// so it stays one entity-path part.
pub fn geom_entity_name(index: usize, name: &str) -> String {
    let clean: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '_' }).collect();
    format!("geom_{index}_{clean}")
}

fn color(rgba: [f32; 4]) -> Color {
    let c = rgba.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
    Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
}

/// The rerun archetype of a shape, in the geom's local frame; `None` for [`GeomKind::Other`].
pub(crate) fn shape_archetype(shape: &GeomShape) -> Option<Box<dyn rerun::AsComponents>> {
    let [a, b, c] = shape.size.map(|v| v as f32);
    let col = [color(shape.rgba)];
    Some(match shape.kind {
        GeomKind::Box => {
            Box::new(Boxes3D::from_half_sizes([[a, b, c]]).with_colors(col).with_fill_mode(FillMode::Solid))
        }
        GeomKind::Plane => {
            let half = |v: f64| if v > 0.0 { v } else { INFINITE_PLANE_HALF_SIZE } as f32;
            let t = PLANE_HALF_THICKNESS as f32;
            Box::new(
                Boxes3D::from_centers_and_half_sizes([[0.0, 0.0, -t]], [[half(shape.size[0]), half(shape.size[1]), t]])
                    .with_colors(col)
                    .with_fill_mode(FillMode::Solid),
            )
        }
        GeomKind::HeightField => match &shape.terrain {
            // The terrain as a triangle mesh: MuJoCo spans x ∈ [−a, a], y ∈ [−b, b] over the
            // grid (row = y, column = x) and scales elevations in [0, 1] by c.
            Some((nrow, ncol, z)) if *nrow >= 2 && *ncol >= 2 => {
                let (nrow, ncol) = (*nrow, *ncol);
                let vertices: Vec<[f32; 3]> = (0..nrow * ncol)
                    .map(|k| {
                        let (i, j) = (k / ncol, k % ncol);
                        let x = (2.0 * j as f32 / (ncol - 1) as f32 - 1.0) * a;
                        let y = (2.0 * i as f32 / (nrow - 1) as f32 - 1.0) * b;
                        [x, y, z[k] * c]
                    })
                    .collect();
                let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(2 * (nrow - 1) * (ncol - 1));
                for i in 0..nrow - 1 {
                    for j in 0..ncol - 1 {
                        let v = |r: usize, q: usize| (r * ncol + q) as u32;
                        triangles.push([v(i, j), v(i, j + 1), v(i + 1, j + 1)]);
                        triangles.push([v(i, j), v(i + 1, j + 1), v(i + 1, j)]);
                    }
                }
                Box::new(rerun::Mesh3D::new(vertices).with_triangle_indices(triangles).with_albedo_factor(col[0].0))
            }
            // No grid data: its bounding box above the base.
            _ => {
                let h = (c / 2.0).max(PLANE_HALF_THICKNESS as f32);
                Box::new(
                    Boxes3D::from_centers_and_half_sizes([[0.0, 0.0, h]], [[a, b, h]])
                        .with_colors(col)
                        .with_fill_mode(FillMode::Solid),
                )
            }
        },
        GeomKind::Capsule => {
            // MuJoCo: centred, half-length b along local z. Rerun: from the origin along +z.
            Box::new(
                Capsules3D::from_lengths_and_radii([2.0 * b], [a])
                    .with_translations([[0.0, 0.0, -b]])
                    .with_colors(col)
                    .with_fill_mode(FillMode::Solid),
            )
        }
        GeomKind::Cylinder => {
            // Both centred on the origin along local z.
            Box::new(
                Cylinders3D::from_lengths_and_radii([2.0 * b], [a]).with_colors(col).with_fill_mode(FillMode::Solid),
            )
        }
        GeomKind::Sphere => Box::new(Ellipsoids3D::from_radii([a]).with_colors(col).with_fill_mode(FillMode::Solid)),
        GeomKind::Ellipsoid => {
            Box::new(Ellipsoids3D::from_half_sizes([[a, b, c]]).with_colors(col).with_fill_mode(FillMode::Solid))
        }
        GeomKind::Other => return None,
    })
}

/// Unit quaternion `[x, y, z, w]` of a row-major rotation matrix (Shepperd's method: the
/// largest of the four candidate pivots, so no cancellation near 180° rotations).
pub fn mat_to_quat_xyzw(m: &[f64; 9]) -> [f64; 4] {
    let (m00, m01, m02, m10, m11, m12, m20, m21, m22) = (m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
    let trace = m00 + m11 + m22;
    let q = if trace >= m00.max(m11).max(m22) {
        let s = 2.0 * (1.0 + trace).sqrt();
        [(m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s]
    } else if m00 >= m11 && m00 >= m22 {
        let s = 2.0 * (1.0 + m00 - m11 - m22).sqrt();
        [0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s]
    } else if m11 >= m22 {
        let s = 2.0 * (1.0 + m11 - m00 - m22).sqrt();
        [(m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s]
    } else {
        let s = 2.0 * (1.0 + m22 - m00 - m11).sqrt();
        [(m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s]
    };
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if n > 0.0 && n.is_finite() { q.map(|v| v / n) } else { [0.0, 0.0, 0.0, 1.0] }
}

pub(crate) fn rerun_quat(m: &[f64; 9]) -> Quaternion {
    Quaternion::from_xyzw(mat_to_quat_xyzw(m).map(|v| v as f32))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Row-major rotation matrix of the unit quaternion [x, y, z, w].
    fn quat_to_mat([x, y, z, w]: [f64; 4]) -> [f64; 9] {
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ]
    }

    #[test]
    fn matrix_to_quaternion_round_trips_on_every_branch() {
        let raw = [
            [0.0, 0.0, 0.0, 1.0],    // identity (trace branch)
            [1.0, 0.0, 0.0, 0.0],    // 180° about x
            [0.0, 1.0, 0.0, 0.0],    // 180° about y
            [0.0, 0.0, 1.0, 0.0],    // 180° about z
            [0.3, -0.5, 0.7, 0.2],   // generic
            [0.1, 0.2, -0.3, 0.9],   // small rotation (trace branch)
            [0.9, 0.1, -0.2, 0.05],  // near 180°
            [-0.1, 0.2, 0.95, 0.01], // near 180° about ~z
        ];
        for q in raw {
            let n = q.iter().map(|v: &f64| v * v).sum::<f64>().sqrt();
            let q = q.map(|v| v / n);
            let got = mat_to_quat_xyzw(&quat_to_mat(q));
            // q and -q are the same rotation.
            let dot: f64 = got.iter().zip(&q).map(|(a, b)| a * b).sum();
            assert!((dot.abs() - 1.0).abs() < 1e-12, "q={q:?} got={got:?}");
        }
    }

    #[test]
    fn entity_names_are_one_path_part() {
        assert_eq!(geom_entity_name(3, "left leg/geom"), "geom_3_left_leg_geom");
        assert_eq!(geom_entity_name(0, "floor"), "geom_0_floor");
    }
}
