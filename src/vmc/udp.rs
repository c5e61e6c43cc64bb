//! VMC over UDP (feature `server`): [`VmcReceiver`] reads datagrams on a
//! port and assembles frames; [`VmcSender`] sends an avatar pose to an
//! address. Both are thin tokio layers over the pure [`super::receive`] and
//! [`super::convert`]; errors name the address.

use std::net::SocketAddr;

use tokio::net::UdpSocket;

use super::convert::VmcPoseEncoder;
use super::receive::{VmcAssembler, VmcFrame, VmcStats};
use crate::error::{Error, ErrorKind, Result, Warning};
use crate::skeleton::{Pose, Skeleton};

/// Largest UDP payload (IPv4): every datagram fits the receive buffer.
const MAX_DATAGRAM: usize = 65_507;

fn io_err(what: String, e: std::io::Error) -> Error {
    Error::new(ErrorKind::Io, what, e.to_string())
}

/// Receives VMC on a UDP port.
#[derive(Debug)]
pub struct VmcReceiver {
    socket: UdpSocket,
    assembler: VmcAssembler,
    buf: Vec<u8>,
    last_error: Option<Error>,
    last_sender: Option<SocketAddr>,
}

impl VmcReceiver {
    /// Binds `addr` (port 0 picks a free one; see [`VmcReceiver::local_addr`]).
    pub async fn bind(addr: SocketAddr) -> Result<Self> {
        let socket = UdpSocket::bind(addr)
            .await
            .map_err(|e| io_err(format!("VMC UDP bind {addr}"), e))?;
        Ok(Self {
            socket,
            assembler: VmcAssembler::new(),
            buf: vec![0; MAX_DATAGRAM],
            last_error: None,
            last_sender: None,
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> Result<SocketAddr> {
        self.socket
            .local_addr()
            .map_err(|e| io_err("VMC UDP socket".into(), e))
    }

    /// Waits for the next complete frame. Malformed datagrams are skipped
    /// (counted in [`VmcStats::bad_packets`], the latest kept as
    /// [`VmcReceiver::last_error`]); only socket errors end the wait with
    /// `Err`.
    pub async fn recv_frame(&mut self) -> Result<VmcFrame> {
        loop {
            let (n, from) = self
                .socket
                .recv_from(&mut self.buf)
                .await
                .map_err(|e| io_err("VMC UDP receive".into(), e))?;
            self.last_sender = Some(from);
            let mut done = None;
            if let Err(e) = self
                .assembler
                .push_packet(&self.buf[..n], |f| done = Some(f.clone()))
            {
                self.last_error = Some(Error::new(
                    e.kind,
                    format!("VMC datagram from {from}, {}", e.context),
                    e.message,
                ));
            }
            if let Some(f) = done {
                return Ok(f);
            }
        }
    }

    /// Counters of the stream so far.
    pub fn stats(&self) -> VmcStats {
        self.assembler.stats()
    }

    /// Pending warnings (unknown bones, NaN values…), taken.
    pub fn take_warnings(&mut self) -> Vec<Warning> {
        self.assembler.take_warnings()
    }

    /// The latest malformed-datagram error, if any.
    pub fn last_error(&self) -> Option<&Error> {
        self.last_error.as_ref()
    }

    /// Where the latest datagram came from.
    pub fn last_sender(&self) -> Option<SocketAddr> {
        self.last_sender
    }
}

/// Sends VMC packets to one address.
#[derive(Debug)]
pub struct VmcSender {
    socket: UdpSocket,
    target: SocketAddr,
}

impl VmcSender {
    /// A sender to `target` from an ephemeral port of the same address family.
    pub async fn new(target: SocketAddr) -> Result<Self> {
        let local: SocketAddr = if target.is_ipv4() {
            "0.0.0.0:0".parse().expect("literal address")
        } else {
            "[::]:0".parse().expect("literal address")
        };
        let socket = UdpSocket::bind(local)
            .await
            .map_err(|e| io_err(format!("VMC UDP sender bind {local}"), e))?;
        Ok(Self { socket, target })
    }

    /// The destination.
    pub fn target(&self) -> SocketAddr {
        self.target
    }

    /// Sends each packet as one datagram; returns the bytes sent.
    pub async fn send_packets(&self, packets: &[Vec<u8>]) -> Result<usize> {
        let mut total = 0;
        for p in packets {
            total += self
                .socket
                .send_to(p, self.target)
                .await
                .map_err(|e| io_err(format!("VMC UDP send to {}", self.target), e))?;
        }
        Ok(total)
    }

    /// Encodes `pose` of `skeleton` with `encoder` and sends it; returns the
    /// bytes sent.
    pub async fn send_pose(
        &self,
        encoder: &mut VmcPoseEncoder,
        skeleton: &Skeleton,
        pose: &Pose,
        time_s: f64,
    ) -> Result<usize> {
        let packets = encoder.encode(skeleton, pose, time_s);
        self.send_packets(packets).await
    }
}
