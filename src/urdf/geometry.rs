//! The geoms of a link and the mesh assets they use.
//!
//! Collision geometry (box, cylinder, capsule, sphere, mesh) becomes geoms
//! that collide with the floor; visual geometry becomes geoms of class
//! `visual` (no collision). Meshes are read once per file and written as
//! one asset per (file, scale): STL, COLLADA and OBJ are converted to
//! binary STL with the scale baked in (`mesh.rs`); MuJoCo's own MSH
//! format is copied, with its `scale` attribute. Assets whose triangles are
//! identical (the same mesh named twice, e.g. as visual and as collision)
//! share one file. Every asset gets its own output name.

use std::collections::hash_map::DefaultHasher;
use std::collections::{BTreeSet, HashMap};
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Vector3};

use super::mesh::{self, SourceMesh};
use super::settings::RobotFile;
use super::tree::pose;
use super::ImportError;

/// Geometry of a geom.
#[derive(Clone, Debug)]
pub enum Shape {
    /// Half sizes.
    Box([f64; 3]),
    Cylinder { radius: f64, half_length: f64 },
    Capsule { radius: f64, half_length: f64 },
    Sphere(f64),
    /// Name of a mesh asset.
    Mesh(String),
}

/// A geom from the URDF.
#[derive(Clone, Debug)]
pub struct GeomSpec {
    pub name: String,
    pub shape: Shape,
    /// Pose in the body frame.
    pub pose: Isometry3<f64>,
    /// Visual only (no collision).
    pub visual: bool,
    /// A collision geom of a link that has visual geoms: hidden (group 3).
    pub hidden: bool,
    pub rgba: Option<[f64; 4]>,
}

/// A mesh asset and the file written for it in the output's `meshes/`.
#[derive(Clone, Debug)]
pub struct MeshAsset {
    /// Asset name (the output file's stem).
    pub name: String,
    /// Path relative to the MJCF, e.g. `meshes/foot.stl`.
    pub file: String,
    /// The file's contents.
    pub bytes: Vec<u8>,
    /// MJCF `scale` (MSH files only: converted meshes have it baked in).
    pub scale: Option<[f64; 3]>,
    /// The URDF meshes it stands for: (filename as the URDF writes it, its scale).
    pub uses: Vec<(String, [f64; 3])>,
    /// The files read (for error messages and for the import's inputs).
    pub sources: Vec<PathBuf>,
    /// Links whose geoms use it.
    pub links: Vec<String>,
    /// Triangles in the asset frame, m (empty for MSH).
    pub triangles: Vec<[[f32; 3]; 3]>,
}

/// Points of a sole link's collision geometry in the link frame, m, from
/// which a sole can be proposed, and what they come from.
#[derive(Clone, Debug, Default)]
pub struct SoleGeometry {
    pub points: Vec<Vector3<f64>>,
    pub sources: Vec<String>,
}

/// Makes the geoms of links and keeps the mesh assets.
pub struct GeometryBuilder<'a> {
    file: &'a RobotFile,
    urdf_dir: PathBuf,
    materials: &'a [urdf_rs::Material],
    geom_names: BTreeSet<String>,
    /// Each mesh file read once: its triangles, or why it cannot be read.
    sources: HashMap<PathBuf, Result<Arc<SourceMesh>, String>>,
    by_key: HashMap<(PathBuf, [u64; 3]), usize>,
    /// Assets by a hash of their triangles.
    by_content: HashMap<u64, Vec<usize>>,
    pub assets: Vec<MeshAsset>,
    pub warnings: Vec<String>,
    /// Sole links whose sole is to be proposed: their collision geometry.
    pub sole_geometry: HashMap<String, SoleGeometry>,
    /// Collision mesh files made of several parts: parts by file name.
    merged_collision: std::collections::BTreeMap<String, usize>,
}

impl<'a> GeometryBuilder<'a> {
    /// `reserved` holds geom names the importer adds itself.
    pub fn new(file: &'a RobotFile, urdf_path: &Path, materials: &'a [urdf_rs::Material], reserved: &[String]) -> Self {
        GeometryBuilder {
            file,
            urdf_dir: urdf_path.parent().map(Path::to_path_buf).unwrap_or_default(),
            materials,
            geom_names: reserved.iter().cloned().collect(),
            sources: HashMap::new(),
            by_key: HashMap::new(),
            by_content: HashMap::new(),
            assets: Vec::new(),
            warnings: Vec::new(),
            sole_geometry: HashMap::new(),
            merged_collision: Default::default(),
        }
    }

    /// The warnings, with one for the collision meshes merged from parts.
    pub fn finish_warnings(&mut self) -> Vec<String> {
        let mut warnings = std::mem::take(&mut self.warnings);
        if !self.merged_collision.is_empty() {
            let list: Vec<String> = self.merged_collision.iter().map(|(f, n)| format!("{f} ({n})")).collect();
            warnings.push(format!(
                "collision meshes made of several parts are merged, and MuJoCo collides with the convex hull of each mesh: {}",
                list.join(", ")
            ));
        }
        warnings
    }

    /// The geoms of a link placed at `body_from_link` in its body.
    pub fn link_geoms(&mut self, link: &urdf_rs::Link, body_from_link: Isometry3<f64>) -> Result<Vec<GeomSpec>, ImportError> {
        let import = &self.file.import;
        let sole = import.soles.iter().find(|s| s.link == link.name);
        if sole.is_some_and(|s| s.needs_proposal()) {
            self.collect_sole_geometry(link)?;
        }
        let mut geoms = Vec::new();
        if sole.is_none_or(|s| s.keep_link_collision) {
            for (k, c) in link.collision.iter().enumerate() {
                if matches!(c.geometry, urdf_rs::Geometry::Mesh { .. }) && !import.collision_meshes {
                    continue;
                }
                let base = c.name.clone().filter(|n| !n.is_empty()).unwrap_or_else(|| {
                    if k == 0 { link.name.clone() } else { format!("{}_collision{k}", link.name) }
                });
                if let Some(shape) = self.shape(link, &c.geometry, false)? {
                    let name = self.unique_geom_name(base);
                    geoms.push(GeomSpec { name, shape, pose: body_from_link * pose(&c.origin), visual: false, hidden: false, rgba: None });
                }
            }
        }
        if import.visual {
            for (k, v) in link.visual.iter().enumerate() {
                if matches!(v.geometry, urdf_rs::Geometry::Mesh { .. }) && !import.visual_meshes {
                    continue;
                }
                let base = match v.name.clone().filter(|n| !n.is_empty()) {
                    Some(n) => n,
                    None if k == 0 => format!("{}_visual", link.name),
                    None => format!("{}_visual{k}", link.name),
                };
                let rgba = v.material.as_ref().and_then(|m| {
                    m.color.as_ref().map(|c| c.rgba.0).or_else(|| {
                        self.materials.iter().find(|g| g.name == m.name && !m.name.is_empty()).and_then(|g| g.color.as_ref()).map(|c| c.rgba.0)
                    })
                });
                if let Some(shape) = self.shape(link, &v.geometry, true)? {
                    let name = self.unique_geom_name(base);
                    geoms.push(GeomSpec { name, shape, pose: body_from_link * pose(&v.origin), visual: true, hidden: false, rgba });
                }
            }
        }
        if geoms.iter().any(|g| g.visual) {
            for g in geoms.iter_mut().filter(|g| !g.visual) {
                g.hidden = true;
            }
        }
        Ok(geoms)
    }

    fn unique_geom_name(&mut self, base: String) -> String {
        let mut name = base.clone();
        let mut k = 1;
        while self.geom_names.contains(&name) {
            k += 1;
            name = format!("{base}_{k}");
        }
        self.geom_names.insert(name.clone());
        name
    }

    /// The MJCF shape of a URDF geometry; None for a visual mesh that cannot be read.
    fn shape(&mut self, link: &urdf_rs::Link, geometry: &urdf_rs::Geometry, visual: bool) -> Result<Option<Shape>, ImportError> {
        use urdf_rs::Geometry as G;
        let bad = |what: &str| ImportError::Geometry { link: link.name.clone(), message: format!("{what} must be positive") };
        let positive = |x: &f64| x.is_finite() && *x > 0.0;
        Ok(Some(match geometry {
            G::Box { size } => {
                if !size.iter().all(positive) {
                    return Err(bad("a <box> size"));
                }
                Shape::Box([size[0] / 2.0, size[1] / 2.0, size[2] / 2.0])
            }
            G::Cylinder { radius, length } => {
                if !(positive(radius) && positive(length)) {
                    return Err(bad("a <cylinder> radius and length"));
                }
                Shape::Cylinder { radius: *radius, half_length: length / 2.0 }
            }
            G::Capsule { radius, length } => {
                if !(positive(radius) && positive(length)) {
                    return Err(bad("a <capsule> radius and length"));
                }
                Shape::Capsule { radius: *radius, half_length: length / 2.0 }
            }
            G::Sphere { radius } => {
                if !positive(radius) {
                    return Err(bad("a <sphere> radius"));
                }
                Shape::Sphere(*radius)
            }
            G::Mesh { filename, scale } => {
                let scale = mesh_scale(link, filename, scale.map(|s| s.0))?;
                let path = self.resolve_mesh(link, filename)?;
                match self.mesh_asset(&link.name, filename, &path, scale) {
                    Ok(name) => {
                        let parts = self.sources.get(&path).and_then(|s| s.as_ref().ok()).map_or(1, |s| s.parts);
                        if !visual && parts > 1 {
                            self.merged_collision.insert(display_file(&path), parts);
                        }
                        Shape::Mesh(name)
                    }
                    Err(message) if visual => {
                        self.warnings.push(format!("link {:?}: visual mesh {filename:?} dropped: {message}", link.name));
                        return Ok(None);
                    }
                    Err(message) => {
                        return Err(ImportError::Mesh {
                            link: link.name.clone(),
                            file: filename.clone(),
                            message: format!("{message}; convert it, or set collision_meshes = false in [import] to drop mesh collision geometry"),
                        })
                    }
                }
            }
        }))
    }

    /// The triangles of a mesh file, read once (none for MSH, which is copied).
    fn source(&mut self, path: &Path, filename: &str) -> Result<Arc<SourceMesh>, String> {
        let extension = extension(path);
        let warnings = &mut self.warnings;
        let entry = self.sources.entry(path.to_path_buf()).or_insert_with(|| {
            if extension == "msh" {
                return Ok(Arc::new(SourceMesh::default()));
            }
            if !mesh::CONVERTED.contains(&extension.as_str()) {
                return Err(format!("it is a .{extension} file: STL, COLLADA (.dae), OBJ and MuJoCo's MSH meshes can be used"));
            }
            let read = mesh::read(path, &extension);
            if let Ok(m) = &read {
                warnings.extend(m.notes.iter().map(|n| format!("mesh {filename:?}: {n}")));
            }
            read.map(Arc::new)
        });
        entry.clone()
    }

    /// The asset of the mesh file at `path` at a scale: its name. Err: why
    /// the file cannot be used.
    fn mesh_asset(&mut self, link: &str, filename: &str, path: &Path, scale: [f64; 3]) -> Result<String, String> {
        let source = self.source(path, filename)?;
        let key = (path.to_path_buf(), scale.map(f64::to_bits));
        if let Some(&index) = self.by_key.get(&key) {
            return Ok(self.note_use(index, filename, scale, path, link));
        }
        let stem = path.file_stem().map(|s| sanitize(&s.to_string_lossy())).unwrap_or_else(|| "mesh".into());
        let (bytes, triangles, mjcf_scale, out_extension) = if extension(path) == "msh" {
            let bytes = std::fs::read(path).map_err(|e| format!("cannot read it: {e}"))?;
            (bytes, Vec::new(), (scale != [1.0; 3]).then_some(scale), "msh")
        } else {
            let triangles = mesh::bake(&source, scale);
            (mesh::binary_stl(&triangles, &display_file(path)), triangles, None, "stl")
        };
        let content = hash_content(&bytes, out_extension);
        if let Some(&index) = self.by_content.get(&content).and_then(|v| v.iter().find(|&&i| same_content(&self.assets[i], &bytes, mjcf_scale))) {
            self.by_key.insert(key, index);
            return Ok(self.note_use(index, filename, scale, path, link));
        }
        let name = self.unique_asset_name(&stem);
        let index = self.assets.len();
        self.assets.push(MeshAsset {
            file: format!("meshes/{name}.{out_extension}"),
            name,
            bytes,
            scale: mjcf_scale,
            uses: Vec::new(),
            sources: Vec::new(),
            links: Vec::new(),
            triangles,
        });
        self.by_key.insert(key, index);
        self.by_content.entry(content).or_default().push(index);
        Ok(self.note_use(index, filename, scale, path, link))
    }

    fn note_use(&mut self, index: usize, filename: &str, scale: [f64; 3], path: &Path, link: &str) -> String {
        let asset = &mut self.assets[index];
        if !asset.uses.iter().any(|(f, s)| f == filename && *s == scale) {
            asset.uses.push((filename.to_string(), scale));
        }
        if !asset.sources.iter().any(|p| p == path) {
            asset.sources.push(path.to_path_buf());
        }
        if !asset.links.iter().any(|l| l == link) {
            asset.links.push(link.to_string());
        }
        asset.name.clone()
    }

    fn unique_asset_name(&self, stem: &str) -> String {
        let taken = |n: &str| self.assets.iter().any(|a| a.name.eq_ignore_ascii_case(n));
        let mut name = stem.to_string();
        let mut k = 1;
        while taken(&name) {
            k += 1;
            name = format!("{stem}_{k}");
        }
        name
    }

    /// Finds a mesh file: `package://PKG/rest` in the robot file's
    /// package folders, then in the URDF's folder and each folder above it
    /// (as `DIR/PKG/rest`, or `DIR/rest` when DIR is the package itself); a
    /// relative path against the URDF's folder; `file://` stripped.
    fn resolve_mesh(&self, link: &urdf_rs::Link, filename: &str) -> Result<PathBuf, ImportError> {
        let mut tried: Vec<PathBuf> = Vec::new();
        if let Some(rest) = filename.strip_prefix("package://") {
            let (package, path) = rest.split_once('/').unwrap_or((rest, ""));
            let folder = self.file.folder();
            for dir in &self.file.import.package_dirs {
                let dir = if dir.is_absolute() { dir.clone() } else { folder.join(dir) };
                tried.push(dir.join(package).join(path));
                tried.push(dir.join(path));
            }
            for dir in self.urdf_dir.ancestors() {
                tried.push(dir.join(package).join(path));
                if dir.file_name().is_some_and(|n| n == package) {
                    tried.push(dir.join(path));
                }
            }
            tried.push(self.urdf_dir.join(path));
        } else {
            let plain = filename.strip_prefix("file://").unwrap_or(filename);
            let p = Path::new(plain);
            tried.push(if p.is_absolute() { p.to_path_buf() } else { self.urdf_dir.join(p) });
        }
        if let Some(found) = tried.iter().find(|c| c.is_file()) {
            return Ok(found.clone());
        }
        let list: Vec<String> = tried.iter().map(|p| p.display().to_string()).collect();
        Err(ImportError::Mesh {
            link: link.name.clone(),
            file: filename.to_string(),
            message: format!(
                "the file does not exist (tried {}){}",
                list.join(", "),
                if filename.starts_with("package://") { "; set package_dirs in [import]" } else { "" }
            ),
        })
    }

    /// Records the collision geometry of a sole link (in the link frame)
    /// for a sole proposal: box, cylinder, capsule and sphere by their
    /// bounding boxes, meshes by their vertices.
    fn collect_sole_geometry(&mut self, link: &urdf_rs::Link) -> Result<(), ImportError> {
        use urdf_rs::Geometry as G;
        let mut found = SoleGeometry::default();
        for c in &link.collision {
            let origin = pose(&c.origin);
            let corners = |h: [f64; 3]| -> Vec<Vector3<f64>> {
                (0..8).map(|i| Vector3::new(if i & 1 == 0 { -h[0] } else { h[0] }, if i & 2 == 0 { -h[1] } else { h[1] }, if i & 4 == 0 { -h[2] } else { h[2] })).collect()
            };
            let (local, what): (Vec<Vector3<f64>>, String) = match &c.geometry {
                G::Box { size } => (corners([size[0] / 2.0, size[1] / 2.0, size[2] / 2.0]), format!("box {} x {} x {} m", size[0], size[1], size[2])),
                G::Cylinder { radius, length } => (corners([*radius, *radius, length / 2.0]), format!("cylinder r {radius} m, length {length} m (its bounding box)")),
                G::Capsule { radius, length } => (corners([*radius, *radius, length / 2.0 + radius]), format!("capsule r {radius} m, length {length} m (its bounding box)")),
                G::Sphere { radius } => (corners([*radius; 3]), format!("sphere r {radius} m (its bounding box)")),
                G::Mesh { filename, scale } => {
                    let scale = mesh_scale(link, filename, scale.map(|s| s.0))?;
                    let path = self.resolve_mesh(link, filename)?;
                    let source = self
                        .source(&path, filename)
                        .map_err(|message| ImportError::Mesh { link: link.name.clone(), file: filename.clone(), message })?;
                    let points = source.triangles.iter().flatten().map(|p| Vector3::new(p[0] * scale[0], p[1] * scale[1], p[2] * scale[2])).collect();
                    (points, format!("mesh {filename}"))
                }
            };
            found.points.extend(local.into_iter().map(|p| (origin * Point3::from(p)).coords));
            found.sources.push(what);
        }
        self.sole_geometry.insert(link.name.clone(), found);
        Ok(())
    }
}

/// A URDF mesh scale, checked; [1, 1, 1] when not given.
fn mesh_scale(link: &urdf_rs::Link, filename: &str, scale: Option<[f64; 3]>) -> Result<[f64; 3], ImportError> {
    let scale = scale.unwrap_or([1.0; 3]);
    if scale.iter().any(|x| !(x.is_finite() && *x != 0.0)) {
        return Err(ImportError::Mesh { link: link.name.clone(), file: filename.into(), message: format!("its scale {scale:?} must be finite and non-zero") });
    }
    Ok(scale)
}

fn hash_content(bytes: &[u8], extension: &str) -> u64 {
    let mut hasher = DefaultHasher::new();
    extension.hash(&mut hasher);
    // A converted STL's 80-byte header names its source: the triangles decide.
    let body = if extension == "stl" { bytes.get(80..).unwrap_or(bytes) } else { bytes };
    body.hash(&mut hasher);
    hasher.finish()
}

fn same_content(asset: &MeshAsset, bytes: &[u8], scale: Option<[f64; 3]>) -> bool {
    let skip = if asset.file.ends_with(".stl") { 80 } else { 0 };
    asset.scale == scale && asset.bytes.len() == bytes.len() && asset.bytes.get(skip..) == bytes.get(skip..)
}

fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default()
}

/// A file name for messages and STL headers.
fn display_file(path: &Path) -> String {
    path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
}

/// A file-name-safe version of a name.
pub fn sanitize(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '_' }).collect()
}
