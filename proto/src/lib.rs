//! The actaim.v1 gRPC API: the messages and the generated client and server
//! of the `Coordinator` service (see `proto/actaim/v1/coordinator.proto`).
//!
//! Only generated code and the descriptor set live here; conversions to
//! domain types belong to the crates that own those types, at their edge.

#![allow(missing_docs, clippy::all, clippy::pedantic)]

/// Generated code of package `actaim.v1`.
pub mod v1 {
    tonic::include_proto!("actaim.v1");
}

/// The serialized FileDescriptorSet of actaim.v1, for server reflection.
pub const FILE_DESCRIPTOR_SET: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/actaim_v1_descriptor.bin"));

/// The largest gRPC message either side accepts. The largest a real
/// worker sends is an observation of `MAX_OBSERVATION_POINTS` points
/// (2.4 MB); anything bigger is refused with RESOURCE_EXHAUSTED before it
/// is buffered.
pub const MAX_MESSAGE_BYTES: usize = 8 << 20;

/// The largest encoder bundle the coordinator stores and a worker fetches
/// (the trained one is a few MB).
pub const MAX_ENCODER_BYTES: usize = 64 << 20;
