//! The iceoryx2 service type of every link: `ipc_threadsafe` with one concept swapped, the
//! event (wake-up) mechanism.
//!
//! iceoryx2's recommended IPC event is a unix datagram socket per listener: a wake-up is a
//! `sendto` and a `recvfrom` through the kernel's socket layer, about as slow as a loopback TCP
//! round trip (`plahx bench cluster --sections roundtrip` measured 31 µs at 64 B, TCP 31 µs).
//! The semaphore trigger keeps a process-shared POSIX semaphore in the event's shared memory
//! instead, so a wake-up is one futex call on each side. Everything else (storage, allocators,
//! connections, monitoring) is `ipc_threadsafe`'s, so node listing and stale-resource cleanup
//! work the same way. Both ends of a link must use this type: the event's files differ.

use core::fmt::Debug;
use iceoryx2::service::ipc_threadsafe;
use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use iceoryx2_cal::shm_allocator::bump_allocator::BumpAllocator;
use iceoryx2_cal::shm_allocator::pool_allocator::PoolAllocator;
use iceoryx2_cal::*;

/// Thread-safe IPC ports whose wake-ups are futexes (see the module header).
#[derive(Debug, Clone)]
pub struct FutexIpc {}

type Base = ipc_threadsafe::Service;

impl iceoryx2::service::Service for FutexIpc {
    type StaticStorage = <Base as iceoryx2::service::Service>::StaticStorage;
    type ConfigSerializer = <Base as iceoryx2::service::Service>::ConfigSerializer;
    type PersistentDynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        dynamic_storage::recommended::PersistentIpc<T>;
    type Bag = <Base as iceoryx2::service::Service>::Bag;
    type DynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        dynamic_storage::recommended::Ipc<T>;
    type ServiceNameHasher = <Base as iceoryx2::service::Service>::ServiceNameHasher;
    type SharedMemory = shared_memory::recommended::Ipc<PoolAllocator>;
    type ResizableSharedMemory = resizable_shared_memory::recommended::Ipc<PoolAllocator>;
    type Connection = <Base as iceoryx2::service::Service>::Connection;
    type Event = event::SemaphoreShmCountingBitSet;
    type Monitoring = <Base as iceoryx2::service::Service>::Monitoring;
    type Reactor = <Base as iceoryx2::service::Service>::Reactor;
    type ArcThreadSafetyPolicy<T: Send + Debug + Abandonable> =
        arc_sync_policy::mutex_protected::MutexProtected<T>;
    type BlackboardMgmt<KeyType: Send + Sync + Debug + ZeroCopySend + 'static> =
        dynamic_storage::recommended::Ipc<KeyType>;
    type BlackboardPayload = shared_memory::recommended::Ipc<BumpAllocator>;
    type UniqueId = <Base as iceoryx2::service::Service>::UniqueId;
}

impl iceoryx2::service::internal::ServiceInternal<FutexIpc> for FutexIpc {}
