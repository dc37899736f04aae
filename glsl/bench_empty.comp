#version 460
// Benchmark kernel (`luch bench --suite kernels`): nothing per ray, the floor of a dispatch over
// the ray queue (launch, indirect arguments, invocation setup).
#include "bindings.glsl"

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

void main() {}
