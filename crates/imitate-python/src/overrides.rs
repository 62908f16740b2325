//! The `config` argument of `train`: a dict whose entries replace single fields of the
//! configuration a run is saved with (`config.json`; `imitate train --print-config` shows it),
//! nested dicts replacing nested fields. Unknown fields are refused with their dotted path.

use crate::errors::bad_arg;
use pyo3::prelude::*;
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

/// `base` with the fields of `overrides` (a Python dict, or `None`) replaced.
pub fn apply<T: Serialize + DeserializeOwned>(
    base: &T,
    overrides: Option<&Bound<'_, PyAny>>,
) -> PyResult<T> {
    let Some(over) = to_json(overrides)? else {
        return serde_json::to_value(base)
            .and_then(serde_json::from_value)
            .map_err(|e| bad_arg("config", e));
    };
    let mut value = serde_json::to_value(base).map_err(|e| bad_arg("config", e))?;
    merge(&mut value, over, "").map_err(|e| bad_arg("config", e))?;
    serde_json::from_value(value).map_err(|e| bad_arg("config", e))
}

/// `overrides` (a Python dict, or `None`) as JSON.
pub fn to_json(overrides: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Value>> {
    let Some(overrides) = overrides.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let text: String = overrides
        .py()
        .import("json")?
        .call_method1("dumps", (overrides,))
        .and_then(|t| t.extract())
        .map_err(|e| bad_arg("config", format!("must be a dict of JSON values: {e}")))?;
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| bad_arg("config", e))
}

/// Replaces the fields of `base` named in `over`; `at` is the dotted path so far.
fn merge(base: &mut Value, over: Value, at: &str) -> Result<(), String> {
    let Value::Object(over) = over else {
        *base = over;
        return Ok(());
    };
    let Value::Object(fields) = base else {
        // A field that is unset (`null`) takes the whole dict.
        *base = Value::Object(over);
        return Ok(());
    };
    for (key, value) in over {
        let path = if at.is_empty() {
            key.clone()
        } else {
            format!("{at}.{key}")
        };
        match fields.get_mut(&key) {
            Some(field) => merge(field, value, &path)?,
            None => {
                let known: Vec<&str> = fields.keys().map(String::as_str).collect();
                return Err(format!(
                    "unknown field `{path}`; known here: {}",
                    known.join(", ")
                ));
            }
        }
    }
    Ok(())
}
