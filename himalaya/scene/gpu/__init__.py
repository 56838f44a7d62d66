"""The scene on the GPU: merged geometry, instances, materials, draws, lights, textures."""
