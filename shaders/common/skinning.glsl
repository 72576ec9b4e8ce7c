// Linear blend skinning (glTF 2.0, 3.7.3): a vertex moves by the weighted sum of its joints'
// matrices, world(joint) * inverse bind, here made camera-relative on the CPU in float64
// (viewer/render/deform_buffers.py). The palette holds this frame's joints, then the previous
// frame's (for velocity). Up to two sets of four influences (JOINTS_0/1, WEIGHTS_0/1).

layout(std430, binding = 5) readonly buffer SkinPalette { mat4 joint_matrices[]; };
uniform int u_joint_count;  // where the previous frame's palette starts

in vec4 in_joints0;  // integer joint indices, exact in float
in vec4 in_weights0;
#if SKIN_SETS > 1
in vec4 in_joints1;
in vec4 in_weights1;
#endif

mat4 skin_matrix(int palette) {
    ivec4 j = ivec4(in_joints0) + palette;
    mat4 m = in_weights0.x * joint_matrices[j.x] + in_weights0.y * joint_matrices[j.y]
           + in_weights0.z * joint_matrices[j.z] + in_weights0.w * joint_matrices[j.w];
#if SKIN_SETS > 1
    ivec4 k = ivec4(in_joints1) + palette;
    m += in_weights1.x * joint_matrices[k.x] + in_weights1.y * joint_matrices[k.y]
       + in_weights1.z * joint_matrices[k.z] + in_weights1.w * joint_matrices[k.w];
#endif
    return m;
}
