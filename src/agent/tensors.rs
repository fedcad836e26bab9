//! Safetensors files of named arrays, without libtorch: the options' weights (which PyTorch's
//! `safetensors.torch.load_file` reads, with metadata saying what the inputs are) and the
//! learners' checkpoints (networks, optimizer state, replay buffer).

use std::collections::BTreeMap;
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors};

use crate::error::{Error, Result};

/// The values of one array.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// 32-bit floats (network parameters, optimizer moments).
    F32(Vec<f32>),
    /// 64-bit floats (observations and rewards in a replay buffer).
    F64(Vec<f64>),
    /// 64-bit integers (actions, flags, counters).
    I64(Vec<i64>),
}

/// One named array and its shape.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    /// Its shape (the product is the number of values).
    pub shape: Vec<usize>,
    /// Its values, row-major.
    pub values: Values,
}

impl Array {
    /// A flat array of 32-bit floats.
    pub fn f32(values: Vec<f32>) -> Self {
        Array { shape: vec![values.len()], values: Values::F32(values) }
    }

    /// A flat array of 64-bit floats.
    pub fn f64(values: Vec<f64>) -> Self {
        Array { shape: vec![values.len()], values: Values::F64(values) }
    }

    /// A flat array of 64-bit integers.
    pub fn i64(values: Vec<i64>) -> Self {
        Array { shape: vec![values.len()], values: Values::I64(values) }
    }

    /// The same values with another shape (of the same size).
    pub fn shaped(mut self, shape: Vec<usize>) -> Self {
        self.shape = shape;
        self
    }
}

/// A safetensors file: named arrays and string metadata.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TensorFile {
    /// The arrays by name.
    pub arrays: BTreeMap<String, Array>,
    /// `__metadata__`: what a reader needs to know to use the arrays.
    pub metadata: BTreeMap<String, String>,
}

impl TensorFile {
    /// Adds an array.
    pub fn insert(&mut self, name: impl Into<String>, array: Array) {
        self.arrays.insert(name.into(), array);
    }

    /// Writes the file atomically. The same arrays and metadata give the same bytes: the header
    /// is written here, its keys sorted (the safetensors crate's writer takes the metadata as a
    /// HashMap, whose order changes from process to process), padded to 8 bytes, the data in
    /// name order.
    pub fn write(&self, path: &Path) -> Result<()> {
        let mut header = serde_json::Map::new();
        if !self.metadata.is_empty() {
            let metadata: serde_json::Map<String, serde_json::Value> =
                self.metadata.iter().map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone()))).collect();
            header.insert("__metadata__".into(), serde_json::Value::Object(metadata));
        }
        let mut data = Vec::new();
        for (name, a) in &self.arrays {
            let n = a.shape.iter().product::<usize>();
            let (dtype, len) = match &a.values {
                Values::F32(v) => ("F32", v.len()),
                Values::F64(v) => ("F64", v.len()),
                Values::I64(v) => ("I64", v.len()),
            };
            if n != len {
                return Err(Error::Failed(format!(
                    "{}: array {name} has {len} values for shape {:?}",
                    path.display(),
                    a.shape
                )));
            }
            let start = data.len();
            match &a.values {
                Values::F32(v) => v.iter().for_each(|x| data.extend_from_slice(&x.to_le_bytes())),
                Values::F64(v) => v.iter().for_each(|x| data.extend_from_slice(&x.to_le_bytes())),
                Values::I64(v) => v.iter().for_each(|x| data.extend_from_slice(&x.to_le_bytes())),
            }
            header.insert(
                name.clone(),
                serde_json::json!({ "dtype": dtype, "shape": a.shape, "data_offsets": [start, data.len()] }),
            );
        }
        let mut text = serde_json::to_string(&serde_json::Value::Object(header)).expect("a JSON header");
        while !text.len().is_multiple_of(8) {
            text.push(' ');
        }
        let mut out = Vec::with_capacity(8 + text.len() + data.len());
        out.extend_from_slice(&(text.len() as u64).to_le_bytes());
        out.extend_from_slice(text.as_bytes());
        out.extend_from_slice(&data);
        crate::io::write_atomic(path, &out)
    }

    /// Reads a file written by [`Self::write`] (or by PyTorch's safetensors: F32, F64, I64 only).
    pub fn read(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
        let bad = |what: String| Error::unusable(path, format!("not a readable safetensors file: {what}"));
        let (_, header) = SafeTensors::read_metadata(&bytes).map_err(|e| bad(format!("{e:?}")))?;
        let tensors = SafeTensors::deserialize(&bytes).map_err(|e| bad(format!("{e:?}")))?;
        let mut file = TensorFile::default();
        if let Some(m) = header.metadata() {
            file.metadata = m.clone().into_iter().collect();
        }
        for (name, view) in tensors.tensors() {
            let data = view.data();
            let values = match view.dtype() {
                Dtype::F32 => {
                    Values::F32(data.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4"))).collect())
                }
                Dtype::F64 => {
                    Values::F64(data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8"))).collect())
                }
                Dtype::I64 => {
                    Values::I64(data.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().expect("8"))).collect())
                }
                other => return Err(bad(format!("array {name} is {other:?}; expected F32, F64 or I64"))),
            };
            file.arrays.insert(name, Array { shape: view.shape().to_vec(), values });
        }
        Ok(file)
    }

    fn get(&self, name: &str) -> std::result::Result<&Array, String> {
        self.arrays.get(name).ok_or_else(|| format!("no array \"{name}\""))
    }

    /// The 32-bit floats of array `name`.
    pub fn f32(&self, name: &str) -> std::result::Result<&[f32], String> {
        match &self.get(name)?.values {
            Values::F32(v) => Ok(v),
            _ => Err(format!("array \"{name}\" is not F32")),
        }
    }

    /// The 64-bit floats of array `name`.
    pub fn f64(&self, name: &str) -> std::result::Result<&[f64], String> {
        match &self.get(name)?.values {
            Values::F64(v) => Ok(v),
            _ => Err(format!("array \"{name}\" is not F64")),
        }
    }

    /// The 64-bit integers of array `name`.
    pub fn i64(&self, name: &str) -> std::result::Result<&[i64], String> {
        match &self.get(name)?.values {
            Values::I64(v) => Ok(v),
            _ => Err(format!("array \"{name}\" is not I64")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_and_metadata_survive_a_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.safetensors");
        let mut file = TensorFile::default();
        file.insert("w", Array::f32(vec![1.5, -2.0, 3.25, 0.0, 1e-9, 7.0]).shaped(vec![2, 3]));
        file.insert("obs", Array::f64(vec![0.1, 1e300]));
        file.insert("steps", Array::i64(vec![-3, 1 << 40]));
        file.metadata.insert("features".into(), "x,y".into());
        file.metadata.insert("a".into(), "1".into());
        file.metadata.insert("z".into(), "2".into());
        file.write(&path).unwrap();
        let back = TensorFile::read(&path).unwrap();
        assert_eq!(back, file);
        assert_eq!(back.f32("w").unwrap()[2], 3.25);
        assert!(back.f32("obs").is_err() && back.f64("nope").is_err());
        let again = dir.path().join("u.safetensors");
        back.write(&again).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&again).unwrap(), "same arrays, same bytes");
        // Regression: the metadata's order came from a HashMap, different in every process;
        // now the header's keys are sorted, so the bytes are fixed.
        let bytes = std::fs::read(&path).unwrap();
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        let header = std::str::from_utf8(&bytes[8..8 + n]).unwrap();
        assert!(header.starts_with(r#"{"__metadata__":{"a":"1","features":"x,y","z":"2"},"obs""#), "{header}");
        assert_eq!(n % 8, 0);
    }

    #[test]
    fn a_file_that_is_not_safetensors_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("junk.safetensors");
        std::fs::write(&path, b"not a tensor file").unwrap();
        let e = TensorFile::read(&path).unwrap_err().to_string();
        assert!(e.contains("junk.safetensors") && e.contains("safetensors"), "{e}");
    }
}
