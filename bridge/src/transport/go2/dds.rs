//! rustdds endpoints for the Go2's sport service: [`Go2Dds`] for the bridge (requests out,
//! state in), and the building blocks both sides use (participant restricted to networks,
//! keyless readers and writers with Cyclone-default QoS, match tracking, draining). The
//! robot's side, for the mocked Go2, is built from the same blocks in `semgeonav-hil`.
//!
//! [`Go2Dds`] owns its own `DomainParticipant` (its own discovery and event-loop threads,
//! started by rustdds) and is `Send` but takes `&mut self` for everything: hand it to the
//! one thread that uses it. Nothing here blocks except [`Go2Dds::wait_matched`], which polls
//! for at most its timeout (writes go into a KeepLast history and never wait for
//! acknowledgements).

use std::net::{IpAddr, Ipv4Addr};
use std::time::{Duration, Instant};

use rustdds::dds::ReadError;
use rustdds::no_key::{DataReader, DataWriter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DataReaderStatus, DataWriterStatus, DomainParticipant, DomainParticipantBuilder, GUID,
    QosPolicies, QosPolicyBuilder, ReadCondition, StatusEvented, Timestamp, Topic, TopicKind,
};
use serde::de::DeserializeOwned;

use super::Go2Error;
use super::types::{
    LOW_STATE_TOPIC, LOW_STATE_TYPE_NAME, LowState, REQUEST_TOPIC, REQUEST_TYPE_NAME, Request,
    SPORT_MODE_STATE_TOPIC, SPORT_MODE_STATE_TYPE_NAME, SportModeState,
};

/// History depth of the bridge's request writer: a short burst of discrete commands
/// (BalanceStand, then Move) survives a lost packet; Cyclone's own default is 1.
pub const REQUEST_WRITER_DEPTH: i32 = 8;
/// History depth of the mock robot's request reader.
pub const REQUEST_READER_DEPTH: i32 = 64;
/// History depth of the bridge's state reader ([`Go2Dds::poll_state`] keeps the newest).
pub const STATE_READER_DEPTH: i32 = 4;
/// History depth of the mock robot's state writer (Cyclone's default).
pub const STATE_WRITER_DEPTH: i32 = 1;

/// How long a Reliable write may block for history space (KeepLast never waits for it).
const MAX_BLOCKING: rustdds::Duration = rustdds::Duration::from_millis(100);
/// Poll period of the `wait_matched` loops.
const MATCH_POLL: Duration = Duration::from_millis(5);
/// Upper bound of `take` calls in one drain (a reader never yields more than its history).
const MAX_TAKES: usize = 1024;

/// Reliable, Volatile, KeepLast(`depth`).
pub fn reliable_qos(depth: i32) -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: MAX_BLOCKING,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
        .build()
}

/// BestEffort, Volatile, KeepLast(`depth`).
pub fn best_effort_qos(depth: i32) -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
        .build()
}

/// 127.0.0.1 alone: `networks` for tests and for a bridge on the robot's own computer.
pub const LOOPBACK: [IpAddr; 1] = [IpAddr::V4(Ipv4Addr::LOCALHOST)];

/// A participant on `domain_id`; with `networks` given (this computer's interface addresses,
/// from [`resolve_networks`]), multicast joins and sends and the advertised unicast locators
/// are restricted to them (rustdds's `with_only_networks`; its unicast sockets still bind the
/// wildcard address, so keep the robot LAN behind a firewall where nothing else may reach
/// them). Empty: every interface.
pub fn participant(domain_id: u16, networks: &[IpAddr]) -> Result<DomainParticipant, Go2Error> {
    let mut builder = DomainParticipantBuilder::new(domain_id).same_host_loopback(true);
    if !networks.is_empty() {
        builder = builder.with_only_networks(networks.iter().copied());
    }
    builder.build().map_err(|source| Go2Error::Create {
        what: "participant",
        source,
    })
}

/// This computer's IPv4 addresses for `networks` (`[robot.go2] networks`): each entry an
/// interface name (`eth0`, `lo`: all its IPv4 addresses) or one of the interfaces' IPv4
/// addresses. Empty in, empty out (every interface).
///
/// # Errors
/// [`Go2Error::Network`] naming the entry that is neither, listing the interfaces there are.
pub fn resolve_networks(networks: &[String]) -> Result<Vec<IpAddr>, Go2Error> {
    if networks.is_empty() {
        return Ok(Vec::new());
    }
    resolve_networks_in(networks, &host_interfaces())
}

/// This computer's network interfaces with their IPv4 addresses (name, addresses).
pub fn host_interfaces() -> Vec<(String, Vec<Ipv4Addr>)> {
    netdev::get_interfaces()
        .into_iter()
        .map(|i| (i.name, i.ipv4.iter().map(|n| n.addr()).collect()))
        .collect()
}

/// [`resolve_networks`] over a given interface list (name, IPv4 addresses).
fn resolve_networks_in(
    networks: &[String],
    interfaces: &[(String, Vec<Ipv4Addr>)],
) -> Result<Vec<IpAddr>, Go2Error> {
    let mut out: Vec<IpAddr> = Vec::new();
    for entry in networks {
        let entry = entry.trim();
        let found: Vec<Ipv4Addr> = match entry.parse::<IpAddr>() {
            Ok(IpAddr::V4(ip)) => interfaces
                .iter()
                .flat_map(|(_, ips)| ips.iter().copied())
                .filter(|a| *a == ip)
                .collect(),
            Ok(IpAddr::V6(_)) => {
                return Err(Go2Error::Network {
                    entry: entry.to_owned(),
                    reason: "DDS runs over IPv4 here: give an IPv4 address or an interface".into(),
                });
            }
            Err(_) => interfaces
                .iter()
                .filter(|(name, _)| name == entry)
                .flat_map(|(_, ips)| ips.iter().copied())
                .collect(),
        };
        if found.is_empty() {
            let known: Vec<String> = interfaces
                .iter()
                .map(|(name, ips)| {
                    let ips: Vec<String> = ips.iter().map(ToString::to_string).collect();
                    format!("{name} [{}]", ips.join(", "))
                })
                .collect();
            return Err(Go2Error::Network {
                entry: entry.to_owned(),
                reason: format!(
                    "no interface has this name or IPv4 address (interfaces: {})",
                    known.join("; ")
                ),
            });
        }
        for ip in found {
            if !out.contains(&IpAddr::V4(ip)) {
                out.push(IpAddr::V4(ip));
            }
        }
    }
    Ok(out)
}

/// The keyless topic `topic` with type name `type_name`.
fn no_key_topic(
    dp: &DomainParticipant,
    topic: &str,
    type_name: &str,
    qos: &QosPolicies,
) -> Result<Topic, Go2Error> {
    dp.create_topic(
        topic.to_owned(),
        type_name.to_owned(),
        qos,
        TopicKind::NoKey,
    )
    .map_err(|source| Go2Error::Create {
        what: "topic",
        source,
    })
}

/// A keyless writer of `D` on `topic` / `type_name`.
pub fn writer<D: serde::Serialize>(
    dp: &DomainParticipant,
    topic: &str,
    type_name: &str,
    qos: QosPolicies,
) -> Result<DataWriter<D>, Go2Error> {
    let create = |what| move |source| Go2Error::Create { what, source };
    let topic = no_key_topic(dp, topic, type_name, &qos)?;
    let publisher = dp.create_publisher(&qos).map_err(create("publisher"))?;
    publisher
        .create_datawriter_no_key_cdr::<D>(&topic, Some(qos))
        .map_err(create("writer"))
}

/// A keyless reader of `D` on `topic` / `type_name`.
pub fn reader<D: DeserializeOwned + 'static>(
    dp: &DomainParticipant,
    topic: &str,
    type_name: &str,
    qos: QosPolicies,
) -> Result<DataReader<D>, Go2Error> {
    let create = |what| move |source| Go2Error::Create { what, source };
    let topic = no_key_topic(dp, topic, type_name, &qos)?;
    let subscriber = dp.create_subscriber(&qos).map_err(create("subscriber"))?;
    subscriber
        .create_datareader_no_key_cdr::<D>(&topic, Some(qos))
        .map_err(create("reader"))
}

/// What the status events of an endpoint pair said so far.
///
/// rustdds matches a remote endpoint on the topic name and QoS alone, so a reader of another
/// type on our topic counts in `readers` although it drops everything we write. Gates that
/// decide whether the other side is there use [`Self::typed_readers`] /
/// [`Self::typed_writers`], which also compare the type name the remote endpoint announced
/// in discovery.
#[derive(Debug, Default)]
pub struct MatchState {
    /// Remote readers matched with our writer now (topic name and QoS only).
    pub readers: i32,
    /// Remote writers matched with our reader now (topic name and QoS only).
    pub writers: i32,
    /// Remote endpoints refused for incompatible QoS.
    pub incompatible: u64,
    matched_readers: Vec<GUID>,
    matched_writers: Vec<GUID>,
    /// Remote endpoints already warned about for another type name.
    mismatched: Vec<GUID>,
}

/// The remote endpoints matched with one of ours, split by the type name they announced.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Peers {
    /// Those that announced our type name: the only destinations of a write.
    pub ours: Vec<GUID>,
    /// Those that announced another type name, with the name each announced: never
    /// destinations.
    pub others: Vec<(GUID, String)>,
}

/// Where a write goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Destinations {
    /// Every matched reader is of our type: a plain write.
    All,
    /// Readers of another type are matched too: a directed write to one reader of ours in
    /// each of these participants (rustdds hands a directed sample to every reader of the
    /// receiving participant that matches the writer, so one per participant reaches each
    /// of ours there once).
    Only(Vec<GUID>),
    /// Nobody to write to: no reader of ours, or one of another type in the same participant
    /// as ours, which no write could leave out (the reason).
    Nobody(String),
}

impl Peers {
    /// "1 announces unitree_api::msg::Request_" / "" when every peer is ours.
    pub fn others_text(&self) -> String {
        let mut names: Vec<&str> = self.others.iter().map(|(_, n)| n.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        match self.others.len() {
            0 => String::new(),
            1 => format!("1 announces {}", names.join(", ")),
            n => format!("{n} announce {}", names.join(", ")),
        }
    }

    /// Where a write must go so that it reaches the readers of our type and no other.
    pub fn destinations(&self) -> Destinations {
        if self.ours.is_empty() {
            return Destinations::Nobody("no reader of our type".into());
        }
        if self.others.is_empty() {
            return Destinations::All;
        }
        if let Some((_, name)) = self
            .others
            .iter()
            .find(|(g, _)| self.ours.iter().any(|o| o.prefix == g.prefix))
        {
            return Destinations::Nobody(format!(
                "a reader announcing {name} shares a participant with ours: no write could \
                 leave it out"
            ));
        }
        let mut one_each: Vec<GUID> = Vec::new();
        for g in &self.ours {
            if !one_each.iter().any(|o| o.prefix == g.prefix) {
                one_each.push(*g);
            }
        }
        Destinations::Only(one_each)
    }
}

/// Writes `data` to `to` (see [`Destinations`]), stamped `at`. Returns how many writes went
/// out (0 for [`Destinations::Nobody`]).
///
/// # Errors
/// The first write rustdds refused, as text.
pub fn write_to<D: Clone, SA: rustdds::no_key::SerializerAdapter<D>>(
    writer: &DataWriter<D, SA>,
    to: &Destinations,
    data: &D,
    at: Timestamp,
) -> Result<usize, String> {
    match to {
        Destinations::Nobody(_) => Ok(0),
        Destinations::All => writer
            .write(data.clone(), Some(at))
            .map(|()| 1)
            .map_err(|e| e.to_string()),
        Destinations::Only(targets) => {
            for guid in targets {
                let options = rustdds::WriteOptionsBuilder::new()
                    .source_timestamp(at)
                    .to_single_reader(*guid)
                    .build();
                writer
                    .write_with_options(data.clone(), options)
                    .map_err(|e| e.to_string())?;
            }
            Ok(targets.len())
        }
    }
}

/// Adds `guid` to `set` on a positive count change, removes it on a negative one.
fn track(set: &mut Vec<GUID>, guid: GUID, change: i32) {
    if change > 0 {
        if !set.contains(&guid) {
            set.push(guid);
        }
    } else if change < 0 {
        set.retain(|g| *g != guid);
    }
}

impl MatchState {
    /// Consumes the pending status events of `writer` (rustdds 0.15's
    /// `get_matched_subscriptions` panics on keyless writers, so the count comes from the
    /// events).
    pub fn update_writer<D, SA: rustdds::no_key::SerializerAdapter<D>>(
        &mut self,
        writer: &DataWriter<D, SA>,
        topic: &str,
    ) {
        while let Some(event) = writer.try_recv_status() {
            match event {
                DataWriterStatus::PublicationMatched {
                    current, reader, ..
                } => {
                    self.readers = current.count();
                    track(&mut self.matched_readers, reader, current.count_change());
                    tracing::debug!(topic, readers = self.readers, "DDS publication matched");
                }
                DataWriterStatus::OfferedIncompatibleQos { last_policy_id, .. } => {
                    self.incompatible += 1;
                    tracing::warn!(
                        topic,
                        ?last_policy_id,
                        "a DDS reader wants incompatible QoS"
                    );
                }
                _ => {}
            }
        }
    }

    /// Consumes the pending status events of `reader`.
    pub fn update_reader<D: 'static, DA: rustdds::no_key::DeserializerAdapter<D> + 'static>(
        &mut self,
        reader: &DataReader<D, DA>,
        topic: &str,
    ) {
        while let Some(event) = reader.try_recv_status() {
            match event {
                DataReaderStatus::SubscriptionMatched {
                    current, writer, ..
                } => {
                    self.writers = current.count();
                    track(&mut self.matched_writers, writer, current.count_change());
                    tracing::debug!(topic, writers = self.writers, "DDS subscription matched");
                }
                DataReaderStatus::RequestedIncompatibleQos { last_policy_id, .. } => {
                    self.incompatible += 1;
                    tracing::warn!(
                        topic,
                        ?last_policy_id,
                        "a DDS writer offers incompatible QoS"
                    );
                }
                _ => {}
            }
        }
    }

    /// The matched remote readers (as of the last [`Self::update_writer`]) whose announced
    /// type name is `type_name`. One that announced another is left out and warned about
    /// once, naming both; one not yet in `dp`'s discovery data is left out until it is.
    pub fn typed_readers(&mut self, dp: &DomainParticipant, topic: &str, type_name: &str) -> i32 {
        self.reader_peers(dp, topic, type_name).ours.len() as i32
    }

    /// The matched remote readers (as of the last [`Self::update_writer`]) split by their
    /// announced type name, as [`Self::typed_readers`] counts them.
    pub fn reader_peers(&mut self, dp: &DomainParticipant, topic: &str, type_name: &str) -> Peers {
        let found: Vec<(GUID, String)> = dp
            .discovered_readers()
            .into_iter()
            .map(|d| {
                let name = d.subscription_topic_data.type_name().clone();
                (d.reader_proxy.remote_reader_guid, name)
            })
            .collect();
        let matched = self.matched_readers.clone();
        self.split_typed(&matched, &found, topic, type_name, "reader")
    }

    /// The matched remote writers (as of the last [`Self::update_reader`]) whose announced
    /// type name is `type_name`, as [`Self::typed_readers`].
    pub fn typed_writers(&mut self, dp: &DomainParticipant, topic: &str, type_name: &str) -> i32 {
        let found: Vec<(GUID, String)> = dp
            .discovered_writers()
            .into_iter()
            .map(|d| {
                let name = d.publication_topic_data.type_name.clone();
                (d.writer_proxy.remote_writer_guid, name)
            })
            .collect();
        let matched = self.matched_writers.clone();
        self.split_typed(&matched, &found, topic, type_name, "writer")
            .ours
            .len() as i32
    }

    /// `matched` split by whether their type name in `found` (GUID, announced type name) is
    /// `type_name`; one not yet in `found` is in neither. Each of another type is warned about
    /// once, naming both type names.
    fn split_typed(
        &mut self,
        matched: &[GUID],
        found: &[(GUID, String)],
        topic: &str,
        type_name: &str,
        kind: &str,
    ) -> Peers {
        let mut peers = Peers::default();
        for guid in matched {
            let Some((_, theirs)) = found.iter().find(|(g, _)| g == guid) else {
                continue;
            };
            if theirs == type_name {
                peers.ours.push(*guid);
                continue;
            }
            peers.others.push((*guid, theirs.clone()));
            if !self.mismatched.contains(guid) {
                self.mismatched.push(*guid);
                tracing::warn!(
                    topic,
                    ours = type_name,
                    theirs = theirs.as_str(),
                    "a DDS {kind} on our topic announces another type name: not counted as \
                     matched, and nothing is written to it"
                );
            }
        }
        peers
    }
}

/// Calls `poll` every [`MATCH_POLL`] until it says true or `timeout` has passed.
pub fn poll_until(timeout: Duration, mut poll: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    loop {
        if poll() {
            return true;
        }
        let elapsed = start.elapsed();
        if elapsed >= timeout {
            return false;
        }
        std::thread::sleep(MATCH_POLL.min(timeout - elapsed));
    }
}

/// Takes every available sample of `reader`, in reception order. Samples that do not decode
/// (for example what a reader may get when a remote writer leaves) are skipped and counted in
/// `skipped`; dispose / unregister notifications never reach the caller.
pub fn drain<D: DeserializeOwned + 'static>(
    reader: &mut DataReader<D>,
    topic: &str,
    skipped: &mut u64,
) -> Vec<D> {
    let mut out = Vec::new();
    for _ in 0..MAX_TAKES {
        match reader.take(usize::MAX, ReadCondition::not_read()) {
            Ok(samples) if samples.is_empty() => break,
            Ok(samples) => out.extend(samples.into_iter().map(|s| s.into_value())),
            // rustdds advances past the failed sample: go on with the next.
            Err(ReadError::Deserialization { reason }) => {
                *skipped += 1;
                tracing::debug!(topic, reason, "skipped an undecodable DDS sample");
            }
            Err(ReadError::UnknownKey { .. }) => *skipped += 1,
            Err(e) => {
                tracing::warn!(topic, error = %e, "DDS read failed");
                break;
            }
        }
    }
    out
}

/// The bridge's side of the sport service: a Reliable writer on `rt/api/sport/request`
/// and BestEffort readers on `rt/sportmodestate` and `rt/lowstate` (battery, motors, feet).
pub struct Go2Dds {
    requests: DataWriter<Request>,
    state: DataReader<SportModeState>,
    low: DataReader<LowState>,
    matched: MatchState,
    skipped: u64,
    low_skipped: u64,
    // Dropped last: the endpoints above belong to it.
    participant: DomainParticipant,
}

impl Go2Dds {
    /// Joins DDS domain `domain_id` (the Go2 uses 0) on `networks` (this computer's addresses
    /// from [`resolve_networks`]; empty: every interface) and creates the endpoints.
    ///
    /// # Errors
    /// [`Go2Error::Create`] if rustdds cannot create an entity (for example no free ports).
    pub fn new(domain_id: u16, networks: &[IpAddr]) -> Result<Self, Go2Error> {
        let dp = participant(domain_id, networks)?;
        let requests = writer(
            &dp,
            REQUEST_TOPIC,
            REQUEST_TYPE_NAME,
            reliable_qos(REQUEST_WRITER_DEPTH),
        )?;
        let state = reader(
            &dp,
            SPORT_MODE_STATE_TOPIC,
            SPORT_MODE_STATE_TYPE_NAME,
            best_effort_qos(STATE_READER_DEPTH),
        )?;
        let low = reader(
            &dp,
            LOW_STATE_TOPIC,
            LOW_STATE_TYPE_NAME,
            best_effort_qos(STATE_READER_DEPTH),
        )?;
        Ok(Self {
            requests,
            state,
            low,
            matched: MatchState::default(),
            skipped: 0,
            low_skipped: 0,
            participant: dp,
        })
    }

    /// Waits, polling the writer's status events, until the sport service's request reader
    /// is matched; `Ok(false)` if it is not within `timeout`. Requests written before are
    /// lost (Volatile), so call this before the first command.
    ///
    /// # Errors
    /// None at present; the `Result` leaves room for a failed participant.
    pub fn wait_matched(&mut self, timeout: Duration) -> Result<bool, Go2Error> {
        Ok(poll_until(timeout, || self.request_readers() > 0))
    }

    /// Remote request readers matched now that announced the request's type name
    /// (non-blocking; see [`MatchState::typed_readers`]).
    pub fn request_readers(&mut self) -> i32 {
        self.request_peers().ours.len() as i32
    }

    /// The matched request readers, split by their announced type name (non-blocking); the
    /// readers of our type are the destinations of [`Self::send`].
    pub fn request_peers(&mut self) -> Peers {
        self.matched.update_writer(&self.requests, REQUEST_TOPIC);
        self.matched
            .reader_peers(&self.participant, REQUEST_TOPIC, REQUEST_TYPE_NAME)
    }

    /// Remote request readers matched now on the topic name and QoS alone, whatever type
    /// they announced (for diagnostics).
    pub fn raw_request_readers(&mut self) -> i32 {
        self.matched.update_writer(&self.requests, REQUEST_TOPIC);
        self.matched.readers
    }

    /// Remote state writers matched now on the topic name and QoS alone (for diagnostics).
    pub fn raw_state_writers(&mut self) -> i32 {
        self.matched
            .update_reader(&self.state, SPORT_MODE_STATE_TOPIC);
        self.matched.writers
    }

    /// Remote state writers matched now that announced SportModeState's type name
    /// (non-blocking).
    pub fn state_writers(&mut self) -> i32 {
        self.matched
            .update_reader(&self.state, SPORT_MODE_STATE_TOPIC);
        self.matched.typed_writers(
            &self.participant,
            SPORT_MODE_STATE_TOPIC,
            SPORT_MODE_STATE_TYPE_NAME,
        )
    }

    /// Remote endpoints refused so far for incompatible QoS.
    pub fn incompatible_qos(&mut self) -> u64 {
        self.matched.update_writer(&self.requests, REQUEST_TOPIC);
        self.matched
            .update_reader(&self.state, SPORT_MODE_STATE_TOPIC);
        self.matched.incompatible
    }

    /// Writes `request` to the matched request readers that announced the request's type
    /// name and to no other ([`Peers::destinations`]: rustdds would send a plain write to
    /// every reader on the topic, whatever its type), with this computer's wall-clock time
    /// as its source timestamp (INFO_TS; without one Cyclone reports the sample's timestamp
    /// as 0).
    ///
    /// # Errors
    /// [`Go2Error::Write`] if rustdds refuses it, or if there is nobody to write to.
    pub fn send(&mut self, request: &Request) -> Result<(), Go2Error> {
        let to = self.request_peers().destinations();
        self.send_to(request, &to)
    }

    /// Writes `request` to `to`, destinations from a [`Self::request_peers`] just made (the
    /// Go2 link looks once a period and sends that period's requests there), stamped as
    /// [`Self::send`] stamps it.
    ///
    /// # Errors
    /// [`Go2Error::Write`] if rustdds refuses it, or if `to` is nobody.
    pub fn send_to(&mut self, request: &Request, to: &Destinations) -> Result<(), Go2Error> {
        if let Destinations::Nobody(why) = to {
            return Err(Go2Error::Write {
                topic: REQUEST_TOPIC,
                reason: format!("not written ({why}, {REQUEST_TYPE_NAME})"),
            });
        }
        write_to(&self.requests, to, request, Timestamp::now())
            .map(|_| ())
            .map_err(|reason| Go2Error::Write {
                topic: REQUEST_TOPIC,
                reason,
            })
    }

    /// The newest state received since the last call, or `None` (non-blocking). Older ones
    /// are dropped; undecodable samples are skipped ([`Self::skipped_samples`]).
    pub fn poll_state(&mut self) -> Option<SportModeState> {
        drain(&mut self.state, SPORT_MODE_STATE_TOPIC, &mut self.skipped).pop()
    }

    /// The newest low-level state received since the last call, or `None` (non-blocking).
    pub fn poll_low_state(&mut self) -> Option<LowState> {
        drain(&mut self.low, LOW_STATE_TOPIC, &mut self.low_skipped).pop()
    }

    /// Low-level state samples skipped because they did not decode.
    pub fn skipped_low_states(&self) -> u64 {
        self.low_skipped
    }

    /// State samples skipped because they did not decode.
    pub fn skipped_samples(&self) -> u64 {
        self.skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_send<T: Send>() {}

    #[test]
    fn the_link_endpoint_is_send() {
        assert_send::<Go2Dds>();
    }

    fn interfaces() -> Vec<(String, Vec<Ipv4Addr>)> {
        vec![
            ("lo".into(), vec![Ipv4Addr::LOCALHOST]),
            (
                "eth0".into(),
                vec![Ipv4Addr::new(192, 0, 2, 99), Ipv4Addr::new(10, 0, 0, 5)],
            ),
            ("wlan0".into(), vec![]),
        ]
    }

    #[test]
    fn networks_resolve_by_interface_name_or_address() {
        let ifs = interfaces();
        let v4 = |a, b, c, d| IpAddr::V4(Ipv4Addr::new(a, b, c, d));
        assert!(resolve_networks_in(&[], &ifs).unwrap().is_empty());
        assert_eq!(
            resolve_networks_in(&["eth0".into()], &ifs).unwrap(),
            vec![v4(192, 0, 2, 99), v4(10, 0, 0, 5)]
        );
        assert_eq!(
            resolve_networks_in(&["192.0.2.99".into(), " lo ".into()], &ifs).unwrap(),
            vec![v4(192, 0, 2, 99), v4(127, 0, 0, 1)]
        );
        assert_eq!(
            resolve_networks_in(&["127.0.0.1".into(), "lo".into()], &ifs).unwrap(),
            LOOPBACK.to_vec(),
            "no duplicates"
        );
    }

    #[test]
    fn a_network_not_on_this_computer_is_refused_by_name() {
        let ifs = interfaces();
        for bad in ["192.0.2.161", "eth1", "wlan0", "::1"] {
            let err = resolve_networks_in(&[bad.into()], &ifs).unwrap_err();
            let text = err.to_string();
            assert!(text.contains("robot.go2.networks"), "{text}");
            assert!(text.contains(bad), "{text}");
        }
        let err = resolve_networks_in(&["eth1".into()], &ifs).unwrap_err();
        assert!(
            err.to_string().contains("eth0 [192.0.2.99, 10.0.0.5]"),
            "{err}"
        );
    }

    #[test]
    fn loopback_resolves_on_this_computer() {
        assert_eq!(resolve_networks(&["lo".into()]).unwrap(), LOOPBACK.to_vec());
    }
}
