//! One duplex shared-memory link: an iceoryx2 node owning, per direction, a publish-subscribe
//! service for frames and an event service for wake-ups.
//!
//! Data: [`ShmSender`] holds the outgoing publisher and notifier, [`ShmReceiver`] the incoming
//! subscriber and listener; both share the node through an `Arc` and are dropped before it
//! (ports before node, as iceoryx2 requires). Every frame carries a [`FrameHeader`] whose
//! sequence number lets the receiver notice a lost frame.

use super::{Direction, LinkId, ShmConfig, ShmError, Side};
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Thread-safe ports, so that the sender and receiver halves are `Send`.
type Ipc = ipc_threadsafe::Service;

/// The user header of every frame. Its layout is part of the wire between two processes: the
/// pinned type name makes iceoryx2 refuse to connect ends built with a different header.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("plahx::shm::FrameHeader.v1")]
pub struct FrameHeader {
    /// 1 for the first frame a sender sends, then +1 per frame.
    pub sequence: u64,
}

/// Polling period while waiting for the peer to open its side (once per link).
const PEER_POLL: Duration = Duration::from_millis(2);

/// The node every port of a link belongs to; shared by the two halves.
struct NodeHandle {
    node: Node<Ipc>,
}

/// The sending half of a link. Sending never blocks.
pub struct ShmSender {
    publisher: Publisher<Ipc, [u8], FrameHeader>,
    notifier: Notifier<Ipc>,
    frames: PubSubFactory<Ipc, [u8], FrameHeader>,
    next_sequence: u64,
    max_frame_len: usize,
    queue_depth: usize,
    // Dropped last: ports must go before their node.
    _node: Arc<NodeHandle>,
}

/// The receiving half of a link. [`ShmReceiver::recv_timeout`] blocks on the event listener;
/// [`ShmReceiver::into_async`] makes it awaitable.
pub struct ShmReceiver {
    subscriber: Subscriber<Ipc, [u8], FrameHeader>,
    listener: Listener<Ipc>,
    frames: PubSubFactory<Ipc, [u8], FrameHeader>,
    expected_sequence: u64,
    spin_before_wait: Duration,
    _node: Arc<NodeHandle>,
}

/// A duplex link between a coordinator and one worker on the same host.
///
/// ```
/// use plahx_proto::shm::{leftover_files, remove_prefix, LinkId, ShmConfig, ShmLink, Side};
/// use std::time::Duration;
/// let config = ShmConfig::unique("doc");
/// let id = LinkId::new("c1", "w1").unwrap();
/// let mut coordinator = ShmLink::open(&config, &id, Side::Coordinator).unwrap();
/// let mut worker = ShmLink::open(&config, &id, Side::Worker).unwrap();
/// coordinator.wait_for_peer(Duration::from_secs(5)).unwrap();
/// coordinator.send(b"hello").unwrap();
/// let frame = worker.recv_timeout(Duration::from_secs(5)).unwrap();
/// assert_eq!(frame.as_deref(), Some(&b"hello"[..]));
/// drop((coordinator, worker));
/// remove_prefix(&config).unwrap();
/// assert!(leftover_files(config.prefix()).unwrap().is_empty());
/// ```
pub struct ShmLink {
    sender: ShmSender,
    receiver: ShmReceiver,
    id: LinkId,
}

impl ShmLink {
    /// Opens this side's ports (creating the services if the peer has not yet). Stale
    /// resources of dead nodes under the same prefix are removed first.
    pub fn open(config: &ShmConfig, id: &LinkId, side: Side) -> Result<Self, ShmError> {
        let report = super::cleanup_stale(config)?;
        if report.removed_dead_nodes + report.failed_dead_nodes > 0 {
            tracing::info!(
                "iceoryx2 prefix {}: removed the resources of {} dead node(s), {} failed",
                config.prefix(),
                report.removed_dead_nodes,
                report.failed_dead_nodes
            );
        }
        let iceoryx_config = config.iceoryx_config()?;
        let node_name = format!("plahx-{id}-{side:?}").replace('/', "-");
        let node = NodeBuilder::new()
            .name(&NodeName::new(&node_name).map_err(|e| ShmError::iceoryx("node name", e))?)
            .config(&iceoryx_config)
            // Ctrl-C belongs to the application, not to iceoryx2.
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(|e| ShmError::iceoryx("create node", e))?;
        let node = Arc::new(NodeHandle { node });
        let sender = open_sender(&node, config, id, side.outgoing())?;
        let receiver = open_receiver(&node, config, id, side.incoming())?;
        Ok(ShmLink {
            sender,
            receiver,
            id: id.clone(),
        })
    }

    /// Waits until the peer has opened its side: its subscriber listens to our frames and its
    /// publisher feeds ours. Frames sent before that are not delivered.
    pub fn wait_for_peer(&self, timeout: Duration) -> Result<(), ShmError> {
        let deadline = Instant::now() + timeout;
        loop {
            let peer_subscribes = self.sender.frames.dynamic_config().number_of_subscribers() >= 1;
            let peer_publishes = self.receiver.frames.dynamic_config().number_of_publishers() >= 1;
            if peer_subscribes && peer_publishes {
                return Ok(());
            }
            if Instant::now() >= deadline {
                return Err(ShmError::PeerTimeout {
                    link: self.id.to_string(),
                    timeout,
                });
            }
            std::thread::sleep(PEER_POLL);
        }
    }

    /// Sends one frame (see [`ShmSender::send`]).
    pub fn send(&mut self, frame: &[u8]) -> Result<(), ShmError> {
        self.sender.send(frame)
    }

    /// Receives one frame (see [`ShmReceiver::recv_timeout`]).
    pub fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<Vec<u8>>, ShmError> {
        self.receiver.recv_timeout(timeout)
    }

    /// The two halves, to be used from different threads.
    pub fn split(self) -> (ShmSender, ShmReceiver) {
        (self.sender, self.receiver)
    }
}

fn open_sender(
    node: &Arc<NodeHandle>,
    config: &ShmConfig,
    id: &LinkId,
    direction: Direction,
) -> Result<ShmSender, ShmError> {
    let frames = frame_service(node, config, id, direction)?;
    let publisher = frames
        .publisher_builder()
        .initial_max_slice_len(config.initial_frame_len.min(config.max_frame_len).max(1))
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        // A full queue means the peer is stuck or gone: report it instead of blocking.
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()
        .map_err(|e| ShmError::iceoryx("create publisher", e))?;
    let notifier = wake_service(node, id, direction)?
        .notifier_builder()
        .create()
        .map_err(|e| ShmError::iceoryx("create notifier", e))?;
    Ok(ShmSender {
        publisher,
        notifier,
        frames,
        next_sequence: 1,
        max_frame_len: config.max_frame_len,
        queue_depth: config.queue_depth,
        _node: node.clone(),
    })
}

fn open_receiver(
    node: &Arc<NodeHandle>,
    config: &ShmConfig,
    id: &LinkId,
    direction: Direction,
) -> Result<ShmReceiver, ShmError> {
    let frames = frame_service(node, config, id, direction)?;
    let subscriber = frames
        .subscriber_builder()
        .buffer_size(config.queue_depth)
        .create()
        .map_err(|e| ShmError::iceoryx("create subscriber", e))?;
    let listener = wake_service(node, id, direction)?
        .listener_builder()
        .create()
        .map_err(|e| ShmError::iceoryx("create listener", e))?;
    Ok(ShmReceiver {
        subscriber,
        listener,
        frames,
        expected_sequence: 1,
        spin_before_wait: config.spin_before_wait,
        _node: node.clone(),
    })
}

fn service_name(id: &LinkId, direction: Direction, kind: &str) -> Result<ServiceName, ShmError> {
    let name = id.service_name(direction, kind);
    ServiceName::new(&name).map_err(|e| ShmError::InvalidName {
        name,
        reason: format!("{e:?}"),
    })
}

fn frame_service(
    node: &NodeHandle,
    config: &ShmConfig,
    id: &LinkId,
    direction: Direction,
) -> Result<PubSubFactory<Ipc, [u8], FrameHeader>, ShmError> {
    node.node
        .service_builder(&service_name(id, direction, "frames")?)
        .publish_subscribe::<[u8]>()
        .user_header::<FrameHeader>()
        .max_publishers(1)
        .max_subscribers(1)
        .history_size(0)
        .subscriber_max_buffer_size(config.queue_depth)
        .subscriber_max_borrowed_samples(1)
        .enable_safe_overflow(false)
        .open_or_create()
        .map_err(|e| ShmError::iceoryx("open frame service", e))
}

fn wake_service(
    node: &NodeHandle,
    id: &LinkId,
    direction: Direction,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>, ShmError> {
    node.node
        .service_builder(&service_name(id, direction, "wake")?)
        .event()
        .max_notifiers(1)
        .max_listeners(1)
        .open_or_create()
        .map_err(|e| ShmError::iceoryx("open wake service", e))
}

impl ShmSender {
    /// Copies `frame` into shared memory, publishes it and wakes the receiver. Fails with
    /// [`ShmError::FrameTooLarge`] above [`ShmConfig::max_frame_len`] (nothing sent) and with
    /// [`ShmError::NotDelivered`] when the peer is gone or has a full queue.
    pub fn send(&mut self, frame: &[u8]) -> Result<(), ShmError> {
        if frame.len() > self.max_frame_len {
            return Err(ShmError::FrameTooLarge {
                len: frame.len(),
                max: self.max_frame_len,
            });
        }
        let mut sample = self
            .publisher
            .loan_slice_uninit(frame.len())
            .map_err(|e| ShmError::iceoryx("loan frame", e))?;
        *sample.user_header_mut() = FrameHeader {
            sequence: self.next_sequence,
        };
        let delivered = sample
            .write_from_slice(frame)
            .send()
            .map_err(|e| ShmError::iceoryx("send frame", e))?;
        if delivered == 0 {
            return Err(ShmError::NotDelivered {
                depth: self.queue_depth,
            });
        }
        self.next_sequence += 1;
        self.notifier
            .notify()
            .map_err(|e| ShmError::iceoryx("notify", e))?;
        Ok(())
    }
}

impl ShmReceiver {
    /// The next frame, waiting at most `timeout`; `Ok(None)` when none came. Frames arrive in
    /// the order they were sent; a gap in sequence numbers is [`ShmError::FramesLost`].
    pub fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<Vec<u8>>, ShmError> {
        self.recv_with_timeout(timeout, <[u8]>::to_vec)
    }

    /// Like [`ShmReceiver::recv_timeout`], but hands the frame to `read` while it is still in
    /// shared memory (no copy; decode a prost message straight from it).
    pub fn recv_with_timeout<R>(
        &mut self,
        timeout: Duration,
        read: impl FnOnce(&[u8]) -> R,
    ) -> Result<Option<R>, ShmError> {
        let start = Instant::now();
        let deadline = start + timeout;
        let spin_until = start + self.spin_before_wait.min(timeout);
        loop {
            if let Some(sample) = self.next_sample()? {
                // Wake-ups of frames taken while spinning are consumed by later waits,
                // which then find nothing and wait again.
                return Ok(Some(read(sample.payload())));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            if now < spin_until {
                std::hint::spin_loop();
                continue;
            }
            // Notifications that arrived since the last wait are counted, so a frame sent
            // between `next_sample` above and this wait wakes us at once.
            self.listener
                .timed_wait(|_| {}, deadline - now)
                .map_err(|e| ShmError::iceoryx("wait for wake-up", e))?;
        }
    }

    /// The next queued frame without waiting, its sequence number checked.
    fn next_sample(&mut self) -> Result<Option<Sample<Ipc, [u8], FrameHeader>>, ShmError> {
        let Some(sample) = self
            .subscriber
            .receive()
            .map_err(|e| ShmError::iceoryx("receive frame", e))?
        else {
            return Ok(None);
        };
        let sequence = sample.user_header().sequence;
        if sequence != self.expected_sequence {
            let expected = self.expected_sequence;
            self.expected_sequence = sequence + 1;
            return Err(ShmError::FramesLost {
                expected,
                received: sequence,
            });
        }
        self.expected_sequence += 1;
        Ok(Some(sample))
    }

    /// The receiver for async code: the listener's socket joins the tokio reactor of the
    /// current runtime, so a task waiting for a frame sleeps in the reactor and the peer's
    /// notification wakes it directly. Fails outside a tokio runtime.
    pub fn into_async(self) -> Result<AsyncShmReceiver, ShmError> {
        if let Err(e) = tokio::runtime::Handle::try_current() {
            return Err(ShmError::iceoryx("register the listener with tokio", e));
        }
        // SAFETY: the descriptor is the listener's, open as long as the listener lives, and
        // the receiver owning it outlives the `AsyncFd`: `AsyncShmReceiver` drops `readable`
        // before `receiver`.
        let readable = unsafe {
            let fd = ListenerFd(self.listener.file_descriptor().native_handle());
            tokio::io::unix::AsyncFd::register_with_interest(fd, tokio::io::Interest::READABLE)
        }
        .map_err(|e| ShmError::iceoryx("register the listener with tokio", e))?;
        Ok(AsyncShmReceiver {
            readable,
            receiver: self,
            failed: false,
        })
    }
}

/// The raw descriptor of a listener's socket, borrowed (never closed here).
#[derive(Debug)]
struct ListenerFd(std::os::fd::RawFd);

impl std::os::fd::AsRawFd for ListenerFd {
    fn as_raw_fd(&self) -> std::os::fd::RawFd {
        self.0
    }
}

/// Frames of a [`ShmReceiver`] for async code ([`ShmReceiver::into_async`]).
pub struct AsyncShmReceiver {
    // Declared first, so dropped first: deregistered while the descriptor is still open.
    readable: tokio::io::unix::AsyncFd<ListenerFd>,
    receiver: ShmReceiver,
    /// An iceoryx2 error other than lost frames was delivered: the link is unusable.
    failed: bool,
}

impl AsyncShmReceiver {
    /// The next frame, in order. A gap is [`ShmError::FramesLost`], after which frames go
    /// on; any other error is delivered once, and `None` follows for good. Cancel-safe: a
    /// `select!` branch that loses takes no frame with it.
    pub async fn recv(&mut self) -> Option<Result<Vec<u8>, ShmError>> {
        self.recv_with(<[u8]>::to_vec).await
    }

    /// [`recv`](Self::recv), handing the frame to `read` in place (in shared memory, no copy):
    /// the daemons decode their messages straight from it.
    pub async fn recv_with<R>(
        &mut self,
        read: impl FnOnce(&[u8]) -> R,
    ) -> Option<Result<R, ShmError>> {
        if self.failed {
            return None;
        }
        let received = self.next_frame(read).await;
        if let Err(e) = &received {
            self.failed = !matches!(e, ShmError::FramesLost { .. });
        }
        Some(received)
    }

    async fn next_frame<R>(&mut self, read: impl FnOnce(&[u8]) -> R) -> Result<R, ShmError> {
        let spin_until = Instant::now() + self.receiver.spin_before_wait;
        loop {
            if let Some(sample) = self.receiver.next_sample()? {
                return Ok(read(sample.payload()));
            }
            if Instant::now() < spin_until {
                // Polling, as the blocking receiver does, but letting the runtime's other
                // tasks run in between.
                tokio::task::yield_now().await;
                continue;
            }
            let mut ready = self
                .readable
                .readable()
                .await
                .map_err(|e| ShmError::iceoryx("wait for wake-up", e))?;
            // Drain the notifications, then forget the readiness; one that arrives after the
            // drain marks the descriptor ready again (tokio compares readiness ticks).
            self.receiver
                .listener
                .try_wait(|_| {})
                .map_err(|e| ShmError::iceoryx("take wake-ups", e))?;
            ready.clear_ready();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shm::{leftover_files, remove_prefix};

    fn pair(config: &ShmConfig) -> (ShmLink, ShmLink) {
        let id = LinkId::new("unit", "w").unwrap();
        let coordinator = ShmLink::open(config, &id, Side::Coordinator).unwrap();
        let worker = ShmLink::open(config, &id, Side::Worker).unwrap();
        coordinator.wait_for_peer(Duration::from_secs(5)).unwrap();
        worker.wait_for_peer(Duration::from_secs(5)).unwrap();
        (coordinator, worker)
    }

    #[test]
    fn frames_over_the_limit_are_refused_and_growth_up_to_it_works() {
        let mut config = ShmConfig::unique("limit");
        config.initial_frame_len = 256;
        config.max_frame_len = 4096;
        let (mut coordinator, mut worker) = pair(&config);
        let err = coordinator.send(&[1; 4097]).unwrap_err();
        assert!(
            matches!(
                err,
                ShmError::FrameTooLarge {
                    len: 4097,
                    max: 4096
                }
            ),
            "{err}"
        );
        // Both directions, sizes past the initial segment: segments grow.
        for len in [0, 1, 256, 257, 4096] {
            let frame: Vec<u8> = (0..len).map(|i| (i % 251) as u8).collect();
            coordinator.send(&frame).unwrap();
            assert_eq!(
                worker.recv_timeout(Duration::from_secs(5)).unwrap(),
                Some(frame.clone())
            );
            worker.send(&frame).unwrap();
            assert_eq!(
                coordinator.recv_timeout(Duration::from_secs(5)).unwrap(),
                Some(frame)
            );
        }
        assert_eq!(
            worker.recv_timeout(Duration::from_millis(10)).unwrap(),
            None
        );
        drop((coordinator, worker));
        remove_prefix(&config).unwrap();
        assert_eq!(
            leftover_files(config.prefix()).unwrap(),
            Vec::<std::path::PathBuf>::new()
        );
    }

    #[test]
    fn a_full_queue_or_a_missing_peer_is_reported() {
        let mut config = ShmConfig::unique("full");
        config.queue_depth = 2;
        let id = LinkId::new("unit", "alone").unwrap();
        let mut alone = ShmLink::open(&config, &id, Side::Coordinator).unwrap();
        assert!(matches!(
            alone.send(b"x"),
            Err(ShmError::NotDelivered { .. })
        ));
        drop(alone);
        let (mut coordinator, mut worker) = pair(&config);
        coordinator.send(b"1").unwrap();
        coordinator.send(b"2").unwrap();
        assert!(matches!(
            coordinator.send(b"3"),
            Err(ShmError::NotDelivered { depth: 2 })
        ));
        assert_eq!(
            worker
                .recv_timeout(Duration::from_secs(1))
                .unwrap()
                .unwrap(),
            b"1"
        );
        assert_eq!(
            worker
                .recv_timeout(Duration::from_secs(1))
                .unwrap()
                .unwrap(),
            b"2"
        );
        drop((coordinator, worker));
        remove_prefix(&config).unwrap();
    }

    #[test]
    fn remove_prefix_refuses_while_a_link_is_open() {
        let config = ShmConfig::unique("busy");
        let (coordinator, worker) = pair(&config);
        assert!(matches!(
            remove_prefix(&config),
            Err(ShmError::StillInUse { alive_nodes: 2, .. })
        ));
        drop((coordinator, worker));
        remove_prefix(&config).unwrap();
        assert!(leftover_files(config.prefix()).unwrap().is_empty());
    }

    #[test]
    fn the_async_receiver_gets_frames_sent_from_another_thread() {
        // Polling first (the default) and sleeping at once take different paths in `recv`.
        for spin in [crate::shm::DEFAULT_SPIN, Duration::ZERO] {
            async_receiver_forwards_frames(spin);
        }
    }

    fn async_receiver_forwards_frames(spin: Duration) {
        let mut config = ShmConfig::unique("async");
        config.spin_before_wait = spin;
        let (coordinator, worker) = pair(&config);
        let (mut to_worker, from_worker) = coordinator.split();
        let (worker_tx, worker_rx) = worker.split();
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        runtime.block_on(async move {
            let mut frames = worker_rx.into_async().unwrap();
            for i in 0..10u8 {
                to_worker.send(&[i; 3]).unwrap();
                assert_eq!(frames.recv().await.unwrap().unwrap(), vec![i; 3]);
            }
            // A frame that comes long after any spin: the task must sleep and be woken.
            let late = std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(30));
                to_worker.send(b"late").unwrap();
                to_worker
            });
            assert_eq!(frames.recv().await.unwrap().unwrap(), b"late");
            drop(late.join().unwrap());
        });
        drop((from_worker, worker_tx));
        remove_prefix(&config).unwrap();
    }
}
