/* Reports the struct layouts the device compiler chose, in the order of
 * cl::layout::expected_probe(). */
kernel void layout_probe(global uint *out) {
    uint k = 0;
    out[k++] = sizeof(LbParams);
    out[k++] = __builtin_offsetof(LbParams, nx);
    out[k++] = __builtin_offsetof(LbParams, px);
    out[k++] = __builtin_offsetof(LbParams, stride);
    out[k++] = __builtin_offsetof(LbParams, bc);
    out[k++] = sizeof(RtNode);
    out[k++] = sizeof(RtTri);
    out[k++] = sizeof(RtTriAttr);
    out[k++] = __builtin_offsetof(RtTriAttr, material);
    out[k++] = sizeof(RtMaterial);
    out[k++] = __builtin_offsetof(RtMaterial, tex_offset);
    out[k++] = sizeof(RtInstance);
    out[k++] = __builtin_offsetof(RtInstance, node_offset);
    out[k++] = sizeof(RtScene);
    out[k++] = sizeof(RtFrame);
    out[k++] = __builtin_offsetof(RtFrame, gslot);
    out[k++] = sizeof(RtCoarse);
    out[k++] = sizeof(RtLight);
    out[k++] = sizeof(RtBake);
    out[k++] = __builtin_offsetof(RtBake, offset);
    out[k++] = __builtin_offsetof(RtBake, codec);
    out[k++] = __builtin_offsetof(RtBake, values);
}
