// Integer hashes for decorrelated per-pixel random numbers.
#ifndef HIMALAYA_HASH_GLSL
#define HIMALAYA_HASH_GLSL

// PCG-based hash (Jarzynski and Olano, "Hash Functions for GPU Rendering", JCGT 2020).
uint pcg_hash(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

#endif
