//! `loop.series`: recorded signals as the Python layer hands them over (`gimbalctl.series`
//! reads the files): per signal, `time` `(n,)`, `values` `(n, 3)` and `interpolation`.

use gimbalctl_core as gc;
use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::reader::{Section, core_error, field_error, join};

/// Names of [`gc::Interpolation`] in scenario files.
pub const INTERPOLATION: &[(&str, gc::Interpolation)] = &[
    ("linear", gc::Interpolation::Linear),
    ("hold", gc::Interpolation::Hold),
];

/// Most samples of one series: as many as a run has at most.
pub const MAX_SERIES_SAMPLES: usize = super::MAX_SAMPLES as usize;

const SIGNAL_KEYS: &[&str] = &["reference", "disturbance", "base_motion"];
const SERIES_KEYS: &[&str] = &["time", "values", "interpolation"];

/// One series, owned.
pub struct SeriesData {
    times: Vec<f64>,
    values: Vec<[f64; 3]>,
    interpolation: gc::Interpolation,
    path: String,
}

/// The recorded signals of a loop, owned.
#[derive(Default)]
pub struct RecordedData {
    reference: Option<SeriesData>,
    disturbance: Option<SeriesData>,
    base_motion: Option<SeriesData>,
}

impl SeriesData {
    fn series(&self) -> PyResult<gc::Series<'_, f64>> {
        gc::Series::new(&self.times, &self.values, self.interpolation, "series")
            .map_err(|e| core_error(&self.path, e))
    }
}

impl RecordedData {
    /// Checks that a recorded base motion has a plant that feels it.
    pub fn check(
        &self,
        plant: &gc::PlantParams<f64>,
        loop_path: &str,
        plant_path: &str,
    ) -> PyResult<()> {
        if self.base_motion.is_some() && plant.model != gc::PlantModel::RigidBody {
            return Err(field_error(
                &join(loop_path, "series.base_motion"),
                format!(
                    "needs {} = \"rigid_body\": the paper's model has no base",
                    join(plant_path, "model")
                ),
            ));
        }
        Ok(())
    }

    /// The series as the core borrows them, checked.
    pub fn recorded(&self) -> PyResult<gc::Recorded<'_, f64>> {
        fn borrow(s: &Option<SeriesData>) -> PyResult<Option<gc::Series<'_, f64>>> {
            s.as_ref().map(SeriesData::series).transpose()
        }
        Ok(gc::Recorded {
            reference: borrow(&self.reference)?,
            disturbance: borrow(&self.disturbance)?,
            base_motion: borrow(&self.base_motion)?,
        })
    }
}

fn series(s: &Section<'_>) -> PyResult<SeriesData> {
    let path = s.path().to_owned();
    let time = s
        .raw("time")?
        .ok_or_else(|| field_error(&join(&path, "time"), "is required (an array of times, s)"))?;
    let values = s
        .raw("values")?
        .ok_or_else(|| field_error(&join(&path, "values"), "is required (an (n, 3) array)"))?;
    let times: PyReadonlyArray1<'_, f64> = time.extract().map_err(|_| {
        field_error(
            &join(&path, "time"),
            "must be a float64 array of shape (n,)",
        )
    })?;
    let values: PyReadonlyArray2<'_, f64> = values.extract().map_err(|_| {
        field_error(
            &join(&path, "values"),
            "must be a float64 array of shape (n, 3)",
        )
    })?;
    let n = times.len();
    // Sizes first: nothing is copied for a series too long or of the wrong shape.
    if n > MAX_SERIES_SAMPLES {
        return Err(field_error(
            &join(&path, "time"),
            format!("{n} samples; at most {MAX_SERIES_SAMPLES} (MAX_SAMPLES)"),
        ));
    }
    if values.shape() != [n, 3] {
        return Err(field_error(
            &join(&path, "values"),
            format!("must have shape ({n}, 3), has {:?}", values.shape()),
        ));
    }
    let times = times.as_array().to_vec();
    let values = values.as_array();
    let values = (0..n)
        .map(|k| [values[(k, 0)], values[(k, 1)], values[(k, 2)]])
        .collect();
    let data = SeriesData {
        times,
        values,
        interpolation: s.choice("interpolation", INTERPOLATION, gc::Interpolation::Linear)?,
        path,
    };
    data.series()?;
    Ok(data)
}

/// The loop's `series` table (none: no recorded signal).
pub fn recorded(loop_object: &Bound<'_, PyAny>, loop_path: &str) -> PyResult<RecordedData> {
    let s = Section::any_keys(loop_object, loop_path)?;
    let Some(table) = s.section("series", SIGNAL_KEYS)? else {
        return Ok(RecordedData::default());
    };
    let read = |key: &str| -> PyResult<Option<SeriesData>> {
        table
            .section(key, SERIES_KEYS)?
            .map(|t| series(&t))
            .transpose()
    };
    Ok(RecordedData {
        reference: read("reference")?,
        disturbance: read("disturbance")?,
        base_motion: read("base_motion")?,
    })
}

/// Refuses a loop with recorded signals where they do not run (batches: Monte Carlo, tuning).
pub fn refuse_recorded(loop_object: &Bound<'_, PyAny>, loop_path: &str) -> PyResult<()> {
    let s = Section::any_keys(loop_object, loop_path)?;
    if s.raw("series")?.is_some() {
        return Err(field_error(
            &join(loop_path, "series"),
            "recorded signals run in simulate only, not in batches (Monte Carlo, tuning)",
        ));
    }
    Ok(())
}
