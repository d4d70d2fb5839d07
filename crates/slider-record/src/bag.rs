//! Reading rosbag2 recordings into one flat list of serialized messages: MCAP storage
//! (a `.mcap` file), SQLite storage (a `.db3` file, rosbag2's `topics` and `messages`
//! tables) or a bag directory (its `metadata.yaml` names the files; without it, every
//! `.mcap`/`.db3` in it, in name order). Decoding is [`crate::import`](mod@crate::import)'s job.
//!
//! A file cut short (a recorder killed mid-write) gives the messages before the cut and a
//! [`BagCut`] saying after which message it stopped; anything else unreadable is a
//! [`BagError`]. Messages keep the file's order; their log time is the bag's receive time
//! (ns).

use std::path::{Path, PathBuf};

/// One serialized message.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    /// Index into [`Bag::topics`].
    pub topic: usize,
    /// The bag's log (receive) time, ns since its clock's epoch.
    pub log_time_ns: i64,
    /// CDR bytes with the encapsulation header.
    pub data: Vec<u8>,
}

/// A topic of the bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagTopic {
    /// The topic's name (`/slider/pose`).
    pub name: String,
    /// `geometry_msgs/msg/PoseStamped`, ...
    pub type_name: String,
    /// `cdr` for ROS 2.
    pub encoding: String,
}

/// Where a file cut short stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct BagCut {
    /// The file that was cut short.
    pub file: String,
    /// Messages read before the cut.
    pub messages_read: usize,
    /// The reader's error at the cut.
    pub reason: String,
}

/// A recording read.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Bag {
    /// Every topic, in the order first seen.
    pub topics: Vec<BagTopic>,
    /// Every message, in file order.
    pub messages: Vec<BagMessage>,
    /// Files that ended early, one entry each.
    pub cuts: Vec<BagCut>,
}

impl Bag {
    /// The index of topic `name`.
    pub fn topic(&self, name: &str) -> Option<usize> {
        self.topics.iter().position(|t| t.name == name)
    }

    fn topic_index(&mut self, name: &str, type_name: &str, encoding: &str) -> usize {
        if let Some(i) = self.topic(name) {
            return i;
        }
        self.topics.push(BagTopic {
            name: name.into(),
            type_name: type_name.into(),
            encoding: encoding.into(),
        });
        self.topics.len() - 1
    }
}

/// Why a recording cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// A file or directory cannot be read.
    #[error("cannot read {path}: {reason}")]
    Read {
        /// The file or directory.
        path: String,
        /// The I/O error.
        reason: String,
    },
    /// A `.mcap` file is not MCAP: its stream cannot be opened, or it fails before the
    /// first message without the MCAP magic (a cut after the magic is a [`BagCut`]).
    #[error("{path}: not an MCAP file: {reason}")]
    Mcap {
        /// The file.
        path: String,
        /// The MCAP reader's error.
        reason: String,
    },
    /// A `.db3` file is not a rosbag2 SQLite database.
    #[error("{path}: not a rosbag2 SQLite file: {reason}")]
    Sqlite {
        /// The file.
        path: String,
        /// SQLite's error.
        reason: String,
    },
    /// A directory holds neither `metadata.yaml` nor `.mcap`/`.db3` files.
    #[error("{path}: a bag directory must hold metadata.yaml or .mcap/.db3 files; found neither")]
    EmptyDir {
        /// The directory.
        path: String,
    },
    /// The path is neither `.mcap`, `.db3`, a directory, `.csv` nor `.tsv`.
    #[error("{path}: unknown recording kind (expected .mcap, .db3, a bag directory, .csv or .tsv)")]
    UnknownKind {
        /// The path given.
        path: String,
    },
    /// An MCAP message names a channel no record declared.
    #[error("{path}: message {index} on channel {channel} that was never declared")]
    UnknownChannel {
        /// The file.
        path: String,
        /// The message's index in the file (from 0).
        index: usize,
        /// The channel id.
        channel: u16,
    },
}

/// Reads a `.mcap` file, a `.db3` file or a bag directory.
pub fn read_bag(path: &Path) -> Result<Bag, BagError> {
    let mut bag = Bag::default();
    if path.is_dir() {
        let files = bag_files(path)?;
        for f in files {
            read_file(&f, &mut bag)?;
        }
    } else {
        read_file(path, &mut bag)?;
    }
    Ok(bag)
}

fn read_file(path: &Path, bag: &mut Bag) -> Result<(), BagError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("mcap") => {
            let bytes = std::fs::read(path).map_err(|e| BagError::Read {
                path: path.display().to_string(),
                reason: e.to_string(),
            })?;
            read_mcap(&bytes, &path.display().to_string(), bag)
        }
        Some("db3") => read_db3(path, bag),
        _ => Err(BagError::UnknownKind {
            path: path.display().to_string(),
        }),
    }
}

/// The storage files of a bag directory: `relative_file_paths` of `metadata.yaml` (read
/// as lines `- NAME` under that key), else every `.mcap`/`.db3` in name order.
fn bag_files(dir: &Path) -> Result<Vec<PathBuf>, BagError> {
    let mut files = Vec::new();
    if let Ok(meta) = std::fs::read_to_string(dir.join("metadata.yaml")) {
        let mut inside = false;
        for line in meta.lines() {
            let t = line.trim();
            if t.starts_with("relative_file_paths:") {
                inside = true;
                continue;
            }
            if inside {
                match t.strip_prefix("- ") {
                    Some(name) => files.push(dir.join(name.trim().trim_matches(['"', '\'']))),
                    None => inside = false,
                }
            }
        }
    }
    if files.is_empty() {
        let rd = std::fs::read_dir(dir).map_err(|e| BagError::Read {
            path: dir.display().to_string(),
            reason: e.to_string(),
        })?;
        files = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("mcap" | "db3")))
            .collect();
        files.sort();
    }
    if files.is_empty() {
        return Err(BagError::EmptyDir {
            path: dir.display().to_string(),
        });
    }
    Ok(files)
}

/// Reads MCAP bytes; `shown` names the file in messages.
pub fn read_mcap(bytes: &[u8], shown: &str, bag: &mut Bag) -> Result<(), BagError> {
    let stream =
        mcap::MessageStream::new_with_options(bytes, mcap::read::Options::IgnoreEndMagic.into())
            .map_err(|e| BagError::Mcap {
                path: shown.into(),
                reason: e.to_string(),
            })?;
    let mut n = 0usize;
    for m in stream {
        match m {
            Ok(m) => {
                let type_name = m
                    .channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default();
                let topic =
                    bag.topic_index(&m.channel.topic, &type_name, &m.channel.message_encoding);
                bag.messages.push(BagMessage {
                    topic,
                    log_time_ns: i64::try_from(m.log_time).unwrap_or(i64::MAX),
                    data: m.data.into_owned(),
                });
                n += 1;
            }
            Err(mcap::McapError::UnknownChannel(_, channel)) => {
                return Err(BagError::UnknownChannel {
                    path: shown.into(),
                    index: n,
                    channel,
                });
            }
            Err(e) => {
                if n == 0 && bag.messages.is_empty() && !bytes.starts_with(mcap::MAGIC) {
                    return Err(BagError::Mcap {
                        path: shown.into(),
                        reason: e.to_string(),
                    });
                }
                bag.cuts.push(BagCut {
                    file: shown.into(),
                    messages_read: n,
                    reason: e.to_string(),
                });
                break;
            }
        }
    }
    Ok(())
}

fn read_db3(path: &Path, bag: &mut Bag) -> Result<(), BagError> {
    let shown = path.display().to_string();
    let err = |e: rusqlite::Error| BagError::Sqlite {
        path: shown.clone(),
        reason: e.to_string(),
    };
    let conn = rusqlite::Connection::open_with_flags(
        path,
        rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY | rusqlite::OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(err)?;
    let mut ids = std::collections::BTreeMap::new();
    {
        let mut st = conn
            .prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
            .map_err(err)?;
        let rows = st
            .query_map([], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    r.get::<_, String>(1)?,
                    r.get::<_, String>(2)?,
                    r.get::<_, String>(3)?,
                ))
            })
            .map_err(err)?;
        for row in rows {
            let (id, name, ty, fmt) = row.map_err(err)?;
            ids.insert(id, bag.topic_index(&name, &ty, &fmt));
        }
    }
    let mut st = conn
        .prepare("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id")
        .map_err(err)?;
    let rows = st
        .query_map([], |r| {
            Ok((
                r.get::<_, i64>(0)?,
                r.get::<_, i64>(1)?,
                r.get::<_, Vec<u8>>(2)?,
            ))
        })
        .map_err(err)?;
    let mut n = 0usize;
    for row in rows {
        match row {
            Ok((tid, t, data)) => {
                let Some(topic) = ids.get(&tid).copied() else {
                    return Err(BagError::UnknownChannel {
                        path: shown,
                        index: n,
                        channel: u16::try_from(tid).unwrap_or(u16::MAX),
                    });
                };
                bag.messages.push(BagMessage {
                    topic,
                    log_time_ns: t,
                    data,
                });
                n += 1;
            }
            Err(e) => {
                bag.cuts.push(BagCut {
                    file: shown.clone(),
                    messages_read: n,
                    reason: e.to_string(),
                });
                break;
            }
        }
    }
    Ok(())
}
