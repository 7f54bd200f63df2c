//! The mocked Go2's DDS endpoint: the robot's side of the sport service (requests in on
//! `rt/api/sport/request`, SportModeState out on `rt/sportmodestate`), built from the
//! bridge's DDS building blocks, so the types, type names and QoS are the ones the bridge
//! uses against the real robot. Only doubles use it: it publishes a robot's state.

use std::net::IpAddr;
use std::time::Duration;

use rustdds::DomainParticipant;
use rustdds::no_key::{DataReader, DataWriter};
use semgeonav_bridge::transport::go2::dds::{self, MatchState};
use semgeonav_bridge::transport::go2::{
    Go2Error, LOW_STATE_TOPIC, LOW_STATE_TYPE_NAME, LowState, REQUEST_TOPIC, REQUEST_TYPE_NAME,
    RESPONSE_TYPE_NAME, Request, Response, SPORT_MODE_STATE_TOPIC, SPORT_MODE_STATE_TYPE_NAME,
    SportModeState, VIDEO_REQUEST_TOPIC, VIDEO_RESPONSE_TOPIC,
};

/// The robot's side, for a mock robot: a Reliable reader on `rt/api/sport/request` and a
/// Reliable writer (Cyclone's default, KeepLast(1)) on `rt/sportmodestate`.
pub struct Go2Endpoint {
    requests: DataReader<Request>,
    state: DataWriter<SportModeState>,
    low: DataWriter<LowState>,
    video_requests: DataReader<Request>,
    video_responses: DataWriter<Response>,
    matched: MatchState,
    skipped: u64,
    // Dropped last: the endpoints above belong to it.
    participant: DomainParticipant,
}

impl Go2Endpoint {
    /// Joins DDS domain `domain_id` and creates the endpoints; `networks` as for
    /// [`Go2Dds::new`](semgeonav_bridge::transport::go2::Go2Dds::new).
    ///
    /// # Errors
    /// [`Go2Error::Create`] if rustdds cannot create an entity.
    pub fn new(domain_id: u16, networks: &[IpAddr]) -> Result<Self, Go2Error> {
        let dp = dds::participant(domain_id, networks)?;
        let requests = dds::reader(
            &dp,
            REQUEST_TOPIC,
            REQUEST_TYPE_NAME,
            dds::reliable_qos(dds::REQUEST_READER_DEPTH),
        )?;
        let state = dds::writer(
            &dp,
            SPORT_MODE_STATE_TOPIC,
            SPORT_MODE_STATE_TYPE_NAME,
            dds::reliable_qos(dds::STATE_WRITER_DEPTH),
        )?;
        let low = dds::writer(
            &dp,
            LOW_STATE_TOPIC,
            LOW_STATE_TYPE_NAME,
            dds::reliable_qos(dds::STATE_WRITER_DEPTH),
        )?;
        let video_requests = dds::reader(
            &dp,
            VIDEO_REQUEST_TOPIC,
            REQUEST_TYPE_NAME,
            dds::reliable_qos(dds::REQUEST_READER_DEPTH),
        )?;
        let video_responses = dds::writer(
            &dp,
            VIDEO_RESPONSE_TOPIC,
            RESPONSE_TYPE_NAME,
            dds::reliable_qos(dds::REQUEST_WRITER_DEPTH),
        )?;
        Ok(Self {
            requests,
            state,
            low,
            video_requests,
            video_responses,
            matched: MatchState::default(),
            skipped: 0,
            participant: dp,
        })
    }

    /// Waits until a bridge is matched both ways (a remote request writer with our request
    /// reader, a remote state reader with our state writer); `Ok(false)` if not within
    /// `timeout`.
    ///
    /// # Errors
    /// None at present.
    pub fn wait_matched(&mut self, timeout: Duration) -> Result<bool, Go2Error> {
        Ok(dds::poll_until(timeout, || {
            self.request_writers() > 0 && self.state_readers() > 0
        }))
    }

    /// Remote request writers matched now that announced the request's type name
    /// (non-blocking).
    pub fn request_writers(&mut self) -> i32 {
        self.matched.update_reader(&self.requests, REQUEST_TOPIC);
        self.matched
            .typed_writers(&self.participant, REQUEST_TOPIC, REQUEST_TYPE_NAME)
    }

    /// Remote state readers matched now that announced SportModeState's type name
    /// (non-blocking).
    pub fn state_readers(&mut self) -> i32 {
        self.matched
            .update_writer(&self.state, SPORT_MODE_STATE_TOPIC);
        self.matched.typed_readers(
            &self.participant,
            SPORT_MODE_STATE_TOPIC,
            SPORT_MODE_STATE_TYPE_NAME,
        )
    }

    /// Remote endpoints refused so far for incompatible QoS.
    pub fn incompatible_qos(&mut self) -> u64 {
        self.matched.update_reader(&self.requests, REQUEST_TOPIC);
        self.matched
            .update_writer(&self.state, SPORT_MODE_STATE_TOPIC);
        self.matched.incompatible
    }

    /// Every request received since the last call, in order (non-blocking).
    pub fn take_requests(&mut self) -> Vec<Request> {
        dds::drain(&mut self.requests, REQUEST_TOPIC, &mut self.skipped)
    }

    /// Publishes `state`.
    ///
    /// # Errors
    /// [`Go2Error::Write`] if rustdds refuses it.
    pub fn publish_state(&mut self, state: &SportModeState) -> Result<(), Go2Error> {
        self.state
            .write(state.clone(), Some(rustdds::Timestamp::now()))
            .map_err(|e| Go2Error::Write {
                topic: SPORT_MODE_STATE_TOPIC,
                reason: e.to_string(),
            })
    }

    /// Every video-service request received since the last call (non-blocking).
    pub fn take_video_requests(&mut self) -> Vec<Request> {
        dds::drain(
            &mut self.video_requests,
            VIDEO_REQUEST_TOPIC,
            &mut self.skipped,
        )
    }

    /// Sends `response` on `rt/api/videohub/response`.
    ///
    /// # Errors
    /// [`Go2Error::Write`] if rustdds refuses it.
    pub fn respond_video(&mut self, response: Response) -> Result<(), Go2Error> {
        self.video_responses
            .write(response, Some(rustdds::Timestamp::now()))
            .map_err(|e| Go2Error::Write {
                topic: VIDEO_RESPONSE_TOPIC,
                reason: e.to_string(),
            })
    }

    /// Publishes `state` on `rt/lowstate`.
    ///
    /// # Errors
    /// [`Go2Error::Write`] if rustdds refuses it.
    pub fn publish_low_state(&mut self, state: &LowState) -> Result<(), Go2Error> {
        self.low
            .write(state.clone(), Some(rustdds::Timestamp::now()))
            .map_err(|e| Go2Error::Write {
                topic: LOW_STATE_TOPIC,
                reason: e.to_string(),
            })
    }

    /// Request samples skipped because they did not decode.
    pub fn skipped_samples(&self) -> u64 {
        self.skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_send<T: Send>() {}

    #[test]
    fn the_endpoint_is_send() {
        assert_send::<Go2Endpoint>();
    }
}
