//! DDS endpoints that a ROS 2 graph sees as ordinary topics, on rustdds (0.15.1, the
//! version the Go2 link is pinned to) without `ros2-client`: only plain publishers and
//! subscribers are needed, and ROS 2's rules for them are few, so the Go2 link's building
//! blocks ([`crate::transport::go2::dds`]) carry them.
//!
//! ROS 2's rules followed here:
//! - the DDS topic is `rt` followed by the fully qualified ROS name (`/odom` -> `rt/odom`);
//! - the DDS type name is `package::msg::dds_::Type_` ([`super::msg::Ros2Message::DDS_TYPE`]);
//! - topics are keyless, data is plain CDR (XCDR1), QoS is volatile with keep-last history.
//!
//! Samples pass through as bytes ([`RawSample`]): rustdds does no decoding, so every sample
//! reaches the bridge's own decoder ([`super::msg`]) and one that does not decode is counted
//! as malformed on its stream instead of vanishing inside the DDS library.

use std::net::IpAddr;

use rustdds::no_key::{DataReader, DataWriter, Decode, DefaultDecoder, DeserializerAdapter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DomainParticipant, QosPolicies, QosPolicyBuilder, RepresentationIdentifier, Timestamp,
    TopicKind,
};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::transport::go2::{Go2Error, dds};

/// A ROS 2 endpoint that cannot be set up or used.
#[derive(Debug, Error)]
pub enum Ros2Error {
    /// A topic name ROS 2 would not accept.
    #[error("ROS 2 topic {name:?}: {why}")]
    TopicName {
        /// The name as configured.
        name: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// `ros2.networks` names something that is not on this computer.
    #[error("ros2.networks: {entry:?}: {reason}")]
    Network {
        /// The entry.
        entry: String,
        /// Why.
        reason: String,
    },
    /// rustdds refused to create an entity.
    #[error("cannot create the ROS 2 {what}")]
    Create {
        /// Which entity.
        what: &'static str,
        /// rustdds's error.
        #[source]
        source: Go2Error,
    },
    /// A write failed.
    #[error("ROS 2 write on {topic} failed: {reason}")]
    Write {
        /// The DDS topic.
        topic: String,
        /// rustdds's reason.
        reason: String,
    },
}

/// Reliability and history depth of one endpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reliable {
    /// Best effort: a lost sample stays lost (ROS 2's sensor-data profile). A best-effort
    /// reader matches reliable and best-effort writers alike.
    BestEffort,
    /// Reliable: lost samples are sent again (ROS 2's default profile). A reliable writer
    /// matches reliable and best-effort readers alike.
    Reliable,
}

/// The QoS of one ROS 2 endpoint: volatile, keep-last `depth`.
pub fn qos(reliability: Reliable, depth: i32) -> QosPolicies {
    let reliability = match reliability {
        Reliable::BestEffort => Reliability::BestEffort,
        Reliable::Reliable => Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        },
    };
    QosPolicyBuilder::new()
        .reliability(reliability)
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: depth.max(1),
        })
        .build()
}

/// The DDS topic of the ROS 2 topic `name`: `rt` + the fully qualified name (a relative
/// name is taken from the root namespace: the bridge runs no node namespace).
///
/// # Errors
/// [`Ros2Error::TopicName`] for a name ROS 2 refuses: empty, a `~` or `{}` substitution, a
/// character other than letters, digits, `_` and `/`, an empty or digit-led token, or a
/// trailing `/`.
pub fn dds_topic(name: &str) -> Result<String, Ros2Error> {
    let bad = |why| Ros2Error::TopicName {
        name: name.to_owned(),
        why,
    };
    let rel = name.strip_prefix('/').unwrap_or(name);
    if rel.is_empty() {
        return Err(bad("empty"));
    }
    if rel.contains(['~', '{', '}']) {
        return Err(bad("substitutions (~, {}) are not resolved here"));
    }
    for token in rel.split('/') {
        if token.is_empty() {
            return Err(bad("an empty token (// or a trailing /)"));
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad("only letters, digits, _ and / are allowed"));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(bad("a token starts with a digit"));
        }
    }
    Ok(format!("rt/{rel}"))
}

/// One sample as it came off the wire: the encapsulation header (as rustdds read it) and
/// the payload, which the `decode` functions of [`super::msg`] read whole.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawSample(pub Vec<u8>);

/// The rustdds adapter that passes samples through as [`RawSample`]s (and writes them).
#[derive(Debug, Clone, Copy)]
pub struct RawAdapter;

/// Every CDR flavour: the bridge's decoder refuses what it cannot read and the sample is
/// counted, rather than dropped unseen by rustdds.
const ENCODINGS: [RepresentationIdentifier; 6] = [
    RepresentationIdentifier::CDR_LE,
    RepresentationIdentifier::CDR_BE,
    RepresentationIdentifier::CDR2_LE,
    RepresentationIdentifier::CDR2_BE,
    RepresentationIdentifier::D_CDR2_LE,
    RepresentationIdentifier::D_CDR2_BE,
];

impl DeserializerAdapter<RawSample> for RawAdapter {
    type Error = std::convert::Infallible;
    type Decoded = RawSample;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &ENCODINGS
    }

    fn transform_decoded(decoded: RawSample) -> RawSample {
        decoded
    }
}

impl DefaultDecoder<RawSample> for RawAdapter {
    type Decoder = RawAdapter;
    const DECODER: Self::Decoder = RawAdapter;
}

impl Decode<'_, RawSample> for RawAdapter {
    type Error = std::convert::Infallible;

    fn decode_bytes(
        self,
        input_bytes: &[u8],
        encoding: RepresentationIdentifier,
    ) -> Result<RawSample, Self::Error> {
        let mut out = Vec::with_capacity(input_bytes.len() + 4);
        out.extend_from_slice(&encoding.to_bytes());
        out.extend_from_slice(&[0, 0]);
        out.extend_from_slice(input_bytes);
        Ok(RawSample(out))
    }
}

impl rustdds::no_key::SerializerAdapter<RawSample> for RawAdapter {
    type Error = std::convert::Infallible;

    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }

    fn to_bytes(value: &RawSample) -> Result<rustdds::bytes::Bytes, Self::Error> {
        // The messages' `encode` writes the header too; rustdds writes its own.
        Ok(rustdds::bytes::Bytes::copy_from_slice(
            value.0.get(4..).unwrap_or_default(),
        ))
    }
}

/// A reader of raw samples.
pub type RawReader = DataReader<RawSample, RawAdapter>;
/// A writer of raw samples.
pub type RawWriter = DataWriter<RawSample, RawAdapter>;

/// A DDS participant for ROS 2 topics.
pub struct Ros2Node {
    participant: DomainParticipant,
}

impl std::fmt::Debug for Ros2Node {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ros2Node").finish_non_exhaustive()
    }
}

impl Ros2Node {
    /// Joins ROS 2 domain `domain_id` (`ROS_DOMAIN_ID`) on `networks` (interface names or
    /// this computer's IPv4 addresses; empty: every interface).
    ///
    /// # Errors
    /// [`Ros2Error::Network`] for a network not on this computer, [`Ros2Error::Create`] when
    /// rustdds cannot create the participant.
    pub fn new(domain_id: u16, networks: &[String]) -> Result<Self, Ros2Error> {
        let networks: Vec<IpAddr> = dds::resolve_networks(networks).map_err(|e| match e {
            Go2Error::Network { entry, reason } => Ros2Error::Network { entry, reason },
            other => Ros2Error::Create {
                what: "participant",
                source: other,
            },
        })?;
        let participant =
            dds::participant(domain_id, &networks).map_err(|source| Ros2Error::Create {
                what: "participant",
                source,
            })?;
        Ok(Self { participant })
    }

    /// The participant (for discovery data and match checks).
    pub fn participant(&self) -> &DomainParticipant {
        &self.participant
    }

    fn topic(
        &self,
        ros_topic: &str,
        dds_type: &str,
        qos: &QosPolicies,
    ) -> Result<(rustdds::Topic, String), Ros2Error> {
        let name = dds_topic(ros_topic)?;
        let topic = self
            .participant
            .create_topic(name.clone(), dds_type.to_owned(), qos, TopicKind::NoKey)
            .map_err(|source| Ros2Error::Create {
                what: "topic",
                source: Go2Error::Create {
                    what: "topic",
                    source,
                },
            })?;
        Ok((topic, name))
    }

    /// A reader of `dds_type` samples on the ROS 2 topic `ros_topic`.
    ///
    /// # Errors
    /// [`Ros2Error::TopicName`], [`Ros2Error::Create`].
    pub fn reader(
        &self,
        ros_topic: &str,
        dds_type: &str,
        qos: QosPolicies,
    ) -> Result<RawReader, Ros2Error> {
        let create = |what| {
            move |source| Ros2Error::Create {
                what,
                source: Go2Error::Create { what, source },
            }
        };
        let (topic, _) = self.topic(ros_topic, dds_type, &qos)?;
        let subscriber = self
            .participant
            .create_subscriber(&qos)
            .map_err(create("subscriber"))?;
        subscriber
            .create_datareader_no_key::<RawSample, RawAdapter>(&topic, Some(qos))
            .map_err(create("reader"))
    }

    /// A writer of `dds_type` samples on the ROS 2 topic `ros_topic`.
    ///
    /// # Errors
    /// [`Ros2Error::TopicName`], [`Ros2Error::Create`].
    pub fn writer(
        &self,
        ros_topic: &str,
        dds_type: &str,
        qos: QosPolicies,
    ) -> Result<RawWriter, Ros2Error> {
        let create = |what| {
            move |source| Ros2Error::Create {
                what,
                source: Go2Error::Create { what, source },
            }
        };
        let (topic, _) = self.topic(ros_topic, dds_type, &qos)?;
        let publisher = self
            .participant
            .create_publisher(&qos)
            .map_err(create("publisher"))?;
        publisher
            .create_datawriter_no_key::<RawSample, RawAdapter>(&topic, Some(qos))
            .map_err(create("writer"))
    }
}

/// Writes one serialized message (`encode`'s output, header included) stamped with this
/// computer's wall-clock time (INFO_TS).
///
/// # Errors
/// [`Ros2Error::Write`].
pub fn write(writer: &RawWriter, topic: &str, message: Vec<u8>) -> Result<(), Ros2Error> {
    writer
        .write(RawSample(message), Some(Timestamp::now()))
        .map_err(|e| Ros2Error::Write {
            topic: topic.to_owned(),
            reason: e.to_string(),
        })
}

/// Writes `message` to `to` (the matched readers of our type and no other), stamped now.
///
/// # Errors
/// [`Ros2Error::Write`] if rustdds refuses a write.
pub fn write_to(
    writer: &RawWriter,
    to: &crate::transport::go2::dds::Destinations,
    topic: &str,
    message: Vec<u8>,
) -> Result<(), Ros2Error> {
    crate::transport::go2::dds::write_to(writer, to, &RawSample(message), Timestamp::now())
        .map(|_| ())
        .map_err(|reason| Ros2Error::Write {
            topic: topic.to_owned(),
            reason,
        })
}

/// Takes every available sample of `reader` in reception order (at most `max` at a time).
pub fn take(reader: &mut RawReader, max: usize) -> Vec<RawSample> {
    match reader.take(max, rustdds::ReadCondition::not_read()) {
        Ok(samples) => samples.into_iter().map(|s| s.into_value()).collect(),
        Err(e) => {
            tracing::debug!(error = %e, "ROS 2 read failed");
            Vec::new()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ros_names_map_to_rt_topics() {
        assert_eq!(
            dds_topic("/camera/camera/depth/image_rect_raw").unwrap(),
            "rt/camera/camera/depth/image_rect_raw"
        );
        assert_eq!(dds_topic("cmd_vel").unwrap(), "rt/cmd_vel");
        for bad in [
            "", "/", "/a//b", "/a/", "~/x", "/{ns}/x", "/a-b", "/2d/x", "/a b",
        ] {
            assert!(dds_topic(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn raw_samples_keep_their_encapsulation() {
        let s = RawAdapter
            .decode_bytes(&[7, 8], RepresentationIdentifier::CDR_BE)
            .unwrap();
        assert_eq!(s.0, vec![0, 0, 0, 0, 7, 8]);
        let out = <RawAdapter as rustdds::no_key::SerializerAdapter<RawSample>>::to_bytes(
            &RawSample(vec![0, 1, 0, 0, 9]),
        )
        .unwrap();
        assert_eq!(&out[..], &[9]);
    }
}
