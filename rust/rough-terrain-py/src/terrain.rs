//! Bindings for `rough_terrain_core::terrain`: heightfields, fractal generators, the estimator,
//! obstacle terrains and wheel contact. Arrays cross as float64 numpy arrays; heights are
//! (ny, nx), row j along x. The surface queries are methods of the base class `Surface`, written
//! once for both `Heightfield` and `Terrain`.

use std::sync::Arc;

use numpy::ndarray::ArrayViewD;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyReadonlyArray2, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::PyClassInitializer;
use rough_terrain_core::terrain::{
    self, Heightfield, Obstacle, Surface, Terrain, Vector3, WheelProbe,
};

use crate::errors::{bad_argument, IntoPyResult};

/// (penetration, point, normal) of a wheel contact.
type ContactTuple = (f64, (f64, f64, f64), (f64, f64, f64));

/// (kind, x_start, x_end, lateral band) of an obstacle.
type ObstacleTuple = (&'static str, f64, f64, Option<(f64, f64)>);

/// (D, H, lags, structure) of a variogram fit.
type EstimateTuple<'py> = (f64, f64, Vec<usize>, Bound<'py, PyArray1<f64>>);

fn heightfield_from_array(
    heights: &PyReadonlyArray2<'_, f64>,
    spacing: f64,
    origin: (f64, f64),
) -> PyResult<Heightfield> {
    let a = heights.as_array();
    let (ny, nx) = a.dim();
    let z: Vec<f64> = a.iter().copied().collect();
    Heightfield::new(nx, ny, spacing, [origin.0, origin.1], z).py()
}

fn same_shape<'a>(
    x: &'a PyReadonlyArrayDyn<'_, f64>,
    y: &'a PyReadonlyArrayDyn<'_, f64>,
) -> PyResult<(ArrayViewD<'a, f64>, ArrayViewD<'a, f64>)> {
    let (xa, ya) = (x.as_array(), y.as_array());
    if xa.shape() != ya.shape() {
        return Err(bad_argument(
            "y",
            format!(
                "shape {:?} differs from the shape {:?} of x",
                ya.shape(),
                xa.shape()
            ),
        ));
    }
    Ok((xa, ya))
}

fn heights_of<'py>(
    py: Python<'py>,
    s: &dyn Surface,
    x: PyReadonlyArrayDyn<'py, f64>,
    y: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let (xa, ya) = same_shape(&x, &y)?;
    let out = numpy::ndarray::Zip::from(&xa)
        .and(&ya)
        .map_collect(|&x, &y| s.height(x, y));
    Ok(out.into_pyarray(py))
}

/// Gradient (last axis: ∂z/∂x, ∂z/∂y) or normal (last axis: x, y, z).
fn vectors_of<'py>(
    py: Python<'py>,
    s: &dyn Surface,
    x: PyReadonlyArrayDyn<'py, f64>,
    y: PyReadonlyArrayDyn<'py, f64>,
    normal: bool,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let (xa, ya) = same_shape(&x, &y)?;
    let width = if normal { 3 } else { 2 };
    let mut v = Vec::with_capacity(xa.len() * width);
    for (&x, &y) in xa.iter().zip(ya.iter()) {
        if normal {
            let n = s.normal(x, y);
            v.extend_from_slice(&[n.x, n.y, n.z]);
        } else {
            let (_, g) = s.height_gradient(x, y);
            v.extend_from_slice(&g);
        }
    }
    let mut shape = xa.shape().to_vec();
    shape.push(width);
    let arr = numpy::ndarray::ArrayD::from_shape_vec(shape, v).map_err(|e| bad_argument("x", e))?;
    Ok(arr.into_pyarray(py))
}

fn section_of<'py>(
    py: Python<'py>,
    s: &dyn Surface,
    origin: (f64, f64),
    direction: (f64, f64),
    s0: f64,
    s1: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let norm = (direction.0 * direction.0 + direction.1 * direction.1).sqrt();
    if !(norm.is_finite() && (norm - 1.0).abs() < 1e-9) {
        return Err(bad_argument(
            "direction",
            format!("{direction:?} must be a unit vector"),
        ));
    }
    let mut pts = Vec::new();
    s.section(
        [origin.0, origin.1],
        [direction.0, direction.1],
        s0,
        s1,
        &mut pts,
    );
    let flat: Vec<f64> = pts.iter().flatten().copied().collect();
    let arr = numpy::ndarray::Array2::from_shape_vec((pts.len(), 2), flat)
        .map_err(|e| bad_argument("section", e))?;
    Ok(arr.into_pyarray(py))
}

fn contact_of(
    s: &dyn Surface,
    centre: (f64, f64, f64),
    axle: (f64, f64, f64),
    radius: f64,
    width: f64,
    slices: usize,
) -> PyResult<Option<ContactTuple>> {
    let mut probe = WheelProbe::new(slices).py()?;
    let c = probe.contact(
        s,
        Vector3::new(centre.0, centre.1, centre.2),
        Vector3::new(axle.0, axle.1, axle.2),
        radius,
        width,
    );
    Ok(c.map(|c| {
        (
            c.penetration,
            (c.point.x, c.point.y, c.point.z),
            (c.normal.x, c.normal.y, c.normal.z),
        )
    }))
}

/// The queries every rigid surface answers (core `Surface`), written once: the base class of
/// `Heightfield` and `Terrain`.
#[pyclass(name = "Surface", module = "rough_terrain_env._core", subclass, frozen)]
pub struct PySurface {
    surface: Arc<dyn Surface>,
}

#[pymethods]
impl PySurface {
    fn height<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArrayDyn<'py, f64>,
        y: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        heights_of(py, &*self.surface, x, y)
    }

    fn gradient<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArrayDyn<'py, f64>,
        y: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        vectors_of(py, &*self.surface, x, y, false)
    }

    fn normal<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArrayDyn<'py, f64>,
        y: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        vectors_of(py, &*self.surface, x, y, true)
    }

    fn section<'py>(
        &self,
        py: Python<'py>,
        origin: (f64, f64),
        direction: (f64, f64),
        s0: f64,
        s1: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        section_of(py, &*self.surface, origin, direction, s0, s1)
    }

    #[pyo3(signature = (centre, axle, radius, width, slices = 3))]
    fn wheel_contact(
        &self,
        centre: (f64, f64, f64),
        axle: (f64, f64, f64),
        radius: f64,
        width: f64,
        slices: usize,
    ) -> PyResult<Option<ContactTuple>> {
        contact_of(&*self.surface, centre, axle, radius, width, slices)
    }
}

/// A regular-grid heightfield with bilinear interpolation (core `Heightfield`).
#[pyclass(
    name = "Heightfield",
    module = "rough_terrain_env._core",
    extends = PySurface,
    frozen
)]
pub struct PyHeightfield {
    inner: Arc<Heightfield>,
}

impl PyHeightfield {
    /// The Python object of `hf`: the surface base and the heightfield share it.
    fn init(hf: Heightfield) -> PyClassInitializer<Self> {
        let inner = Arc::new(hf);
        let surface: Arc<dyn Surface> = inner.clone();
        PyClassInitializer::from(PySurface { surface }).add_subclass(Self { inner })
    }

    fn object(py: Python<'_>, hf: Heightfield) -> PyResult<Py<Self>> {
        Py::new(py, Self::init(hf))
    }
}

#[pymethods]
impl PyHeightfield {
    #[new]
    #[pyo3(signature = (heights, spacing, origin = (0.0, 0.0)))]
    fn new(
        heights: PyReadonlyArray2<'_, f64>,
        spacing: f64,
        origin: (f64, f64),
    ) -> PyResult<PyClassInitializer<Self>> {
        Ok(Self::init(heightfield_from_array(
            &heights, spacing, origin,
        )?))
    }

    /// Heights, a new (ny, nx) array.
    #[getter]
    fn heights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let h = &self.inner;
        let arr = numpy::ndarray::Array2::from_shape_vec((h.ny(), h.nx()), h.heights().to_vec())
            .map_err(|e| bad_argument("heights", e))?;
        Ok(arr.into_pyarray(py))
    }

    #[getter]
    fn spacing(&self) -> f64 {
        self.inner.spacing()
    }

    #[getter]
    fn origin(&self) -> (f64, f64) {
        let o = self.inner.origin();
        (o[0], o[1])
    }

    #[getter]
    fn shape(&self) -> (usize, usize) {
        (self.inner.ny(), self.inner.nx())
    }

    #[getter]
    fn section_tolerance(&self) -> f64 {
        self.inner.section_tolerance()
    }

    fn with_section_tolerance(&self, py: Python<'_>, tolerance: f64) -> PyResult<Py<Self>> {
        let hf = (*self.inner)
            .clone()
            .with_section_tolerance(tolerance)
            .py()?;
        Self::object(py, hf)
    }
}

/// Ground (plane or heightfield) plus obstacles (core `Terrain`).
#[pyclass(
    name = "Terrain",
    module = "rough_terrain_env._core",
    extends = PySurface,
    frozen
)]
pub struct PyTerrain {
    inner: Arc<Terrain>,
}

impl PyTerrain {
    fn object(py: Python<'_>, terrain: Terrain) -> PyResult<Py<Self>> {
        let inner = Arc::new(terrain);
        let surface: Arc<dyn Surface> = inner.clone();
        Py::new(
            py,
            PyClassInitializer::from(PySurface { surface }).add_subclass(Self { inner }),
        )
    }

    fn with(&self, py: Python<'_>, o: Obstacle, lateral: Option<(f64, f64)>) -> PyResult<Py<Self>> {
        let o = match lateral {
            Some((lo, hi)) => o.with_lateral_extent(lo, hi).py()?,
            None => o,
        };
        Self::object(py, (*self.inner).clone().with_obstacle(o))
    }
}

#[pymethods]
impl PyTerrain {
    /// The plane z = z0 + gx x + gy y.
    #[staticmethod]
    #[pyo3(signature = (z0 = 0.0, gradient = (0.0, 0.0)))]
    fn plane(py: Python<'_>, z0: f64, gradient: (f64, f64)) -> PyResult<Py<Self>> {
        Self::object(py, Terrain::plane(z0, [gradient.0, gradient.1]).py()?)
    }

    #[staticmethod]
    fn on_heightfield(py: Python<'_>, ground: PyRef<'_, PyHeightfield>) -> PyResult<Py<Self>> {
        Self::object(py, Terrain::on_heightfield((*ground.inner).clone()))
    }

    /// A copy with a bump (rectangular block) added.
    #[pyo3(signature = (x_start, length, height, lateral = None))]
    fn with_bump(
        &self,
        py: Python<'_>,
        x_start: f64,
        length: f64,
        height: f64,
        lateral: Option<(f64, f64)>,
    ) -> PyResult<Py<Self>> {
        self.with(py, Obstacle::bump(x_start, length, height).py()?, lateral)
    }

    /// A copy with a ramp (incline, then a vertical drop-off) added.
    #[pyo3(signature = (x_start, length, height, lateral = None))]
    fn with_ramp(
        &self,
        py: Python<'_>,
        x_start: f64,
        length: f64,
        height: f64,
        lateral: Option<(f64, f64)>,
    ) -> PyResult<Py<Self>> {
        self.with(py, Obstacle::ramp(x_start, length, height).py()?, lateral)
    }

    /// A copy with a ditch (rectangular trench) added.
    #[pyo3(signature = (x_start, width, depth, lateral = None))]
    fn with_ditch(
        &self,
        py: Python<'_>,
        x_start: f64,
        width: f64,
        depth: f64,
        lateral: Option<(f64, f64)>,
    ) -> PyResult<Py<Self>> {
        self.with(py, Obstacle::ditch(x_start, width, depth).py()?, lateral)
    }

    /// Obstacles as (kind, x_start, x_end, lateral or None).
    #[getter]
    fn obstacles(&self) -> Vec<ObstacleTuple> {
        self.inner
            .obstacles()
            .iter()
            .map(|o| {
                let kind = match o.shape() {
                    terrain::ObstacleShape::Bump { .. } => "bump",
                    terrain::ObstacleShape::Ramp { .. } => "ramp",
                    terrain::ObstacleShape::Ditch { .. } => "ditch",
                };
                (
                    kind,
                    o.x_start(),
                    o.x_end(),
                    o.lateral_extent().map(|[a, b]| (a, b)),
                )
            })
            .collect()
    }
}

#[pyfunction]
fn midpoint_displacement(
    py: Python<'_>,
    iterations: u32,
    fractal_dimension: f64,
    size: f64,
    amplitude: f64,
    seed: u64,
) -> PyResult<Py<PyHeightfield>> {
    let hf = terrain::midpoint_displacement(iterations, fractal_dimension, size, amplitude, seed);
    PyHeightfield::object(py, hf.py()?)
}

#[pyfunction]
#[pyo3(signature = (coarse, spacing, iterations, fractal_dimension, amplitude, seed, origin = (0.0, 0.0)))]
#[allow(clippy::too_many_arguments)]
fn densify(
    py: Python<'_>,
    coarse: PyReadonlyArray2<'_, f64>,
    spacing: f64,
    iterations: u32,
    fractal_dimension: f64,
    amplitude: f64,
    seed: u64,
    origin: (f64, f64),
) -> PyResult<Py<PyHeightfield>> {
    let c = heightfield_from_array(&coarse, spacing, origin)?;
    let hf = terrain::densify(&c, iterations, fractal_dimension, amplitude, seed).py()?;
    PyHeightfield::object(py, hf)
}

#[pyfunction]
fn spectral_surface(
    py: Python<'_>,
    n: usize,
    fractal_dimension: f64,
    size: f64,
    rms: f64,
    seed: u64,
) -> PyResult<Py<PyHeightfield>> {
    let hf = terrain::spectral_surface(n, fractal_dimension, size, rms, seed).py()?;
    PyHeightfield::object(py, hf)
}

/// (D, H, lags, structure) of the variogram fit; `lags` None for the default lags.
#[pyfunction]
#[pyo3(signature = (heights, spacing, lags = None))]
fn estimate_fractal_dimension<'py>(
    py: Python<'py>,
    heights: PyReadonlyArray2<'py, f64>,
    spacing: f64,
    lags: Option<Vec<usize>>,
) -> PyResult<EstimateTuple<'py>> {
    let hf = heightfield_from_array(&heights, spacing, (0.0, 0.0))?;
    let est = match lags {
        Some(l) => terrain::estimate_fractal_dimension_with_lags(&hf, &l),
        None => terrain::estimate_fractal_dimension(&hf),
    }
    .py()?;
    Ok((
        est.fractal_dimension,
        est.hurst,
        est.lags,
        PyArray1::from_vec(py, est.structure),
    ))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySurface>()?;
    m.add_class::<PyHeightfield>()?;
    m.add_class::<PyTerrain>()?;
    m.add_function(wrap_pyfunction!(midpoint_displacement, m)?)?;
    m.add_function(wrap_pyfunction!(densify, m)?)?;
    m.add_function(wrap_pyfunction!(spectral_surface, m)?)?;
    m.add_function(wrap_pyfunction!(estimate_fractal_dimension, m)?)?;
    Ok(())
}
