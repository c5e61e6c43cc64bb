//! File formats: readers and writers for BVH, glTF / GLB / VRM and VRM Animation.

pub mod gltf;
