//! TensorBoard's event files, written while a run trains, so that `tensorboard --logdir runs/`
//! shows every run live: one file per run, `RUN/events.out.tfevents.hsg`, of scalar summaries
//! with the run's primitive step as the global step.
//!
//! The format is TensorFlow's, written here in about a hundred lines rather than through a crate
//! (`tensorboard-rs` 0.5.9 pulls in protobuf 2 and image 0.23, its proto crate last released in
//! 2022; `tboard` 0.1 runs prost-build at build time, which wants `protoc`, not on a fresh
//! machine here): a file of TFRecords, each `length (u64
//! LE) | masked CRC32C of length (u32 LE) | data | masked CRC32C of data (u32 LE)`, whose data is
//! an `Event` protocol buffer (`wall_time` 1, `step` 2, `file_version` 3, `summary` 5), a
//! `Summary` holding `Value`s of (`tag` 1, `simple_value` 2). The first record names the
//! version, `brain.Event:2`, as TensorFlow's writers do.
//!
//! A resumed run continues the same file: [`EventWriter::resume`] first cuts it back to the
//! records of the steps the checkpoint holds (a process killed after its checkpoint may have
//! written later ones, and a record cut short), so no step is written twice. Wall times are the
//! only bytes that differ between two runs of one seed.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use super::best::BestNetworks;
use super::records::{EpisodeRecord, EvalPoint};
use crate::agent::learner::OptionLearner;
use crate::error::{Error, Result};

/// Primitive steps between two writes of the learners' scalars: at the first episode end past
/// each multiple (an episode's own scalars are written at every episode end).
pub const LEARNER_EVERY: u64 = 5_000;

/// The event file's name in a run folder (TensorBoard reads files whose names hold `tfevents`).
pub const EVENT_FILE: &str = "events.out.tfevents.hsg";

/// Appends scalar summaries to a run's event file.
pub struct EventWriter {
    path: PathBuf,
    file: BufWriter<File>,
}

/// One event read back from a file: its step and its scalars (tag, value); the version record
/// has none.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarEvent {
    /// The global step.
    pub step: i64,
    /// The scalars, by tag.
    pub values: Vec<(String, f32)>,
}

impl EventWriter {
    /// A new event file in `run_dir` (replacing one there), starting with the version record.
    pub fn create(run_dir: &Path) -> Result<Self> {
        let path = run_dir.join(EVENT_FILE);
        let file = File::create(&path).map_err(|source| Error::Write { path: path.clone(), source })?;
        let mut writer = EventWriter { path, file: BufWriter::new(file) };
        writer.write_record(&event(wall_time(), 0, Some("brain.Event:2"), &[]))?;
        writer.flush()?;
        Ok(writer)
    }

    /// Continues `run_dir`'s event file after a checkpoint at `step`: records of later steps,
    /// and a last record cut short, are dropped first. A run without one starts one.
    pub fn resume(run_dir: &Path, step: u64) -> Result<Self> {
        let path = run_dir.join(EVENT_FILE);
        let Ok(bytes) = std::fs::read(&path) else { return Self::create(run_dir) };
        let mut keep = 0;
        for (end, event) in records(&bytes) {
            if u64::try_from(event.step).map_or(true, |s| s > step) {
                break;
            }
            keep = end;
        }
        if keep == 0 {
            return Self::create(run_dir);
        }
        let write_error = |source| Error::Write { path: path.clone(), source };
        let file = OpenOptions::new().write(true).open(&path).map_err(write_error)?;
        file.set_len(keep as u64).map_err(write_error)?;
        let file = OpenOptions::new().append(true).open(&path).map_err(write_error)?;
        Ok(EventWriter { path, file: BufWriter::new(file) })
    }

    /// Writes one event of `values` (tag, value) at `step`.
    pub fn scalars(&mut self, step: u64, values: &[(String, f64)]) -> Result<()> {
        if values.is_empty() {
            return Ok(());
        }
        self.write_record(&event(wall_time(), step as i64, None, values))
    }

    /// Hands what was written to the file, for a TensorBoard that reads it meanwhile.
    pub fn flush(&mut self) -> Result<()> {
        self.file.flush().map_err(|source| Error::Write { path: self.path.clone(), source })
    }

    fn write_record(&mut self, data: &[u8]) -> Result<()> {
        let length = (data.len() as u64).to_le_bytes();
        let mut record = Vec::with_capacity(data.len() + 16);
        record.extend_from_slice(&length);
        record.extend_from_slice(&masked_crc32c(&length).to_le_bytes());
        record.extend_from_slice(data);
        record.extend_from_slice(&masked_crc32c(data).to_le_bytes());
        self.file.write_all(&record).map_err(|source| Error::Write { path: self.path.clone(), source })
    }
}

/// A finished episode's scalars: `episode/return`, `episode/length`, `episode/success` (0 or 1),
/// `episode/options_run`, `episode/subgoals_reached` (metrics.csv's columns).
pub fn episode_scalars(record: &EpisodeRecord) -> Vec<(String, f64)> {
    [
        ("return", record.ret),
        ("length", record.length as f64),
        ("success", f64::from(u8::from(record.success))),
        ("options_run", record.options_run as f64),
        ("subgoals_reached", record.subgoals_reached as f64),
    ]
    .into_iter()
    .map(|(name, value)| (format!("episode/{name}"), value))
    .collect()
}

/// An evaluation's scalars (`eval_every`): `eval/mean_return`, `eval/success_rate`,
/// `eval/mean_length`.
pub fn eval_scalars(point: &EvalPoint) -> Vec<(String, f64)> {
    [("mean_return", point.mean_return), ("success_rate", point.success_rate), ("mean_length", point.mean_length)]
        .into_iter()
        .map(|(name, value)| (format!("eval/{name}"), value))
        .collect()
}

/// The learners' scalars, tagged by their weights files' names: with a hierarchy,
/// `option/NAME/reach_rate` (its training calls that reached the subgoal, of the last 100) and
/// each learner's own ([`OptionLearner::scalars`]: `epsilon` and `loss` for DQN,
/// `learning_rate`, `action_std` and `loss` for PPO); the flat agent's as `flat/epsilon`, ...
pub fn learner_scalars(
    names: &[String],
    learners: &[Box<dyn OptionLearner>],
    calls: Option<&BestNetworks>,
) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for (o, (name, learner)) in names.iter().zip(learners).enumerate() {
        let prefix = if calls.is_some() { format!("option/{name}") } else { name.clone() };
        if let Some(rate) = calls.and_then(|c| c.recent_rate(o)) {
            out.push((format!("{prefix}/reach_rate"), rate));
        }
        out.extend(learner.scalars().into_iter().map(|(key, value)| (format!("{prefix}/{key}"), value)));
    }
    out
}

/// Reads an event file's records back, up to the first one cut short or corrupt.
pub fn read_events(path: &Path) -> Result<Vec<ScalarEvent>> {
    let bytes = std::fs::read(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
    Ok(records(&bytes).into_iter().map(|(_, event)| event).collect())
}

fn wall_time() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// Each whole record whose checksums hold, with the offset just past it.
fn records(bytes: &[u8]) -> Vec<(usize, ScalarEvent)> {
    let mut out = Vec::new();
    let mut at = 0;
    while at + 12 <= bytes.len() {
        let length = &bytes[at..at + 8];
        let n = u64::from_le_bytes(length.try_into().unwrap_or_default()) as usize;
        let end = at.saturating_add(16).saturating_add(n);
        if u32_at(bytes, at + 8) != Some(masked_crc32c(length)) || end > bytes.len() {
            break;
        }
        let data = &bytes[at + 12..at + 12 + n];
        match (u32_at(bytes, at + 12 + n), parse_event(data)) {
            (Some(crc), Some(event)) if crc == masked_crc32c(data) => out.push((end, event)),
            _ => break,
        }
        at = end;
    }
    out
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    bytes.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// An `Event`: wall time, step, and either the file version or a summary of scalars.
fn event(wall_time: f64, step: i64, file_version: Option<&str>, values: &[(String, f64)]) -> Vec<u8> {
    let mut out = vec![0x09]; // field 1, 64-bit
    out.extend_from_slice(&wall_time.to_le_bytes());
    out.push(0x10); // field 2, varint
    varint(&mut out, step as u64);
    if let Some(version) = file_version {
        length_delimited(&mut out, 3, version.as_bytes());
    }
    if !values.is_empty() {
        let mut summary = Vec::new();
        for (tag, value) in values {
            let mut v = Vec::new();
            length_delimited(&mut v, 1, tag.as_bytes());
            v.push(0x15); // field 2, 32-bit
            v.extend_from_slice(&(*value as f32).to_le_bytes());
            length_delimited(&mut summary, 1, &v);
        }
        length_delimited(&mut out, 5, &summary);
    }
    out
}

fn varint(out: &mut Vec<u8>, mut value: u64) {
    while value >= 0x80 {
        out.push((value as u8) | 0x80);
        value >>= 7;
    }
    out.push(value as u8);
}

fn length_delimited(out: &mut Vec<u8>, field: u8, bytes: &[u8]) {
    out.push(field << 3 | 2);
    varint(out, bytes.len() as u64);
    out.extend_from_slice(bytes);
}

/// The fields of a protocol buffer message: (field number, value), where a value is a varint,
/// fixed bytes or a length-delimited slice.
fn fields(mut bytes: &[u8]) -> Option<Vec<(u64, &[u8], u64)>> {
    let mut out = Vec::new();
    while !bytes.is_empty() {
        let key = read_varint(&mut bytes)?;
        let (field, wire) = (key >> 3, key & 7);
        match wire {
            0 => {
                let v = read_varint(&mut bytes)?;
                out.push((field, &[][..], v));
            }
            1 | 5 => {
                let n = if wire == 1 { 8 } else { 4 };
                let (v, rest) = (bytes.get(..n)?, bytes.get(n..)?);
                out.push((field, v, 0));
                bytes = rest;
            }
            2 => {
                let n = read_varint(&mut bytes)? as usize;
                let (v, rest) = (bytes.get(..n)?, bytes.get(n..)?);
                out.push((field, v, 0));
                bytes = rest;
            }
            _ => return None,
        }
    }
    Some(out)
}

fn read_varint(bytes: &mut &[u8]) -> Option<u64> {
    let mut value = 0u64;
    for shift in (0..64).step_by(7) {
        let (&b, rest) = bytes.split_first()?;
        *bytes = rest;
        value |= u64::from(b & 0x7f) << shift;
        if b < 0x80 {
            return Some(value);
        }
    }
    None
}

fn parse_event(data: &[u8]) -> Option<ScalarEvent> {
    let mut event = ScalarEvent { step: 0, values: Vec::new() };
    for (field, bytes, number) in fields(data)? {
        match field {
            2 => event.step = number as i64,
            5 => {
                for (_, value, _) in fields(bytes)?.into_iter().filter(|f| f.0 == 1) {
                    let (mut tag, mut simple) = (String::new(), 0f32);
                    for (f, b, _) in fields(value)? {
                        match f {
                            1 => tag = String::from_utf8(b.to_vec()).ok()?,
                            2 => simple = f32::from_le_bytes(b.try_into().ok()?),
                            _ => {}
                        }
                    }
                    event.values.push((tag, simple));
                }
            }
            _ => {}
        }
    }
    Some(event)
}

/// CRC-32C (Castagnoli), as TFRecord checksums use, masked as TensorFlow masks it (a checksum of
/// data that holds checksums is otherwise weak): rotate right by 15, add 0xa282ead8.
fn masked_crc32c(bytes: &[u8]) -> u32 {
    let crc = crc32c(bytes);
    (crc.rotate_right(15)).wrapping_add(0xa282_ead8)
}

fn crc32c(bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut table = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 { 0x82f6_3b78 ^ (c >> 1) } else { c >> 1 };
                k += 1;
            }
            table[i] = c;
            i += 1;
        }
        table
    };
    !bytes.iter().fold(!0u32, |crc, &b| TABLE[((crc ^ u32::from(b)) & 0xff) as usize] ^ (crc >> 8))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_matches_the_standard_check_value() {
        // The check value of CRC-32C (RFC 3720's iSCSI polynomial) for "123456789".
        assert_eq!(crc32c(b"123456789"), 0xe306_9283);
        assert_eq!(crc32c(b""), 0);
    }

    #[test]
    fn the_version_record_is_tensorflows_bytes() {
        // TensorFlow's first record of an event file at wall time 0: the length, its masked
        // CRC, `Event{wall_time: 0, step: 0, file_version: "brain.Event:2"}`, its masked CRC.
        let data = event(0.0, 0, Some("brain.Event:2"), &[]);
        let mut expected = vec![0x09, 0, 0, 0, 0, 0, 0, 0, 0, 0x10, 0, 0x1a, 13];
        expected.extend_from_slice(b"brain.Event:2");
        assert_eq!(data, expected);
    }

    #[test]
    fn scalars_read_back_and_a_resume_drops_later_steps_and_a_torn_record() {
        let dir = tempfile::tempdir().unwrap();
        let mut w = EventWriter::create(dir.path()).unwrap();
        for step in [10u64, 20, 30] {
            w.scalars(step, &[("episode/return".into(), step as f64), ("x/y".into(), -0.5)]).unwrap();
        }
        w.flush().unwrap();
        drop(w);
        let path = dir.path().join(EVENT_FILE);
        let mut bytes = std::fs::read(&path).unwrap();
        bytes.extend_from_slice(&[1, 2, 3]); // a record cut short by a kill
        std::fs::write(&path, &bytes).unwrap();
        let events = read_events(&path).unwrap();
        assert_eq!(events.len(), 4);
        assert_eq!(
            events[2],
            ScalarEvent { step: 20, values: vec![("episode/return".into(), 20.0), ("x/y".into(), -0.5)] }
        );

        let mut w = EventWriter::resume(dir.path(), 20).unwrap();
        w.scalars(25, &[("episode/return".into(), 25.0)]).unwrap();
        w.flush().unwrap();
        let steps: Vec<i64> = read_events(&path).unwrap().iter().map(|e| e.step).collect();
        assert_eq!(steps, [0, 10, 20, 25]);
    }
}
