# Every kernel variant the runtime can load, by name. Each shaders/<name>.comp is compiled as
# kernel <name>; variants of one source differ only by -D defines and are listed below.
# A shader that does not compile fails the build.
file(GLOB comp_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.comp)
foreach(src ${comp_sources})
  get_filename_component(name ${src} NAME_WE)
  casg_add_shader(NAME ${name} SOURCE ${name}.comp)
endforeach()

# Variants.
# gemm: scalar columns, 16 x 8 per lane. gemm_v4: vec4 columns, 16 x 4 vec4s per lane.
# _ta: A stored [K,M] (weight gradients); _tb: B stored [N,K].
casg_add_shader(NAME gemm_v4 SOURCE gemm.comp DEFINES VEC4)
casg_add_shader(NAME gemm_ta SOURCE gemm.comp DEFINES TRANS_A TN=8u)
casg_add_shader(NAME gemm_ta_v4 SOURCE gemm.comp DEFINES TRANS_A VEC4)
casg_add_shader(NAME gemm_tb SOURCE gemm.comp DEFINES TRANS_B TN=8u)
# gemm_tiled: the same products in shared-memory 64 x 64 tiles (discrete GPUs); _ta and _tb as above.
casg_add_shader(NAME gemm_tiled_ta SOURCE gemm_tiled.comp DEFINES TRANS_A)
casg_add_shader(NAME gemm_tiled_tb SOURCE gemm_tiled.comp DEFINES TRANS_B)
# adam_update: the parameter update (mode 0); adam_grads: gradient clipping and zeroing (modes 1, 2).
casg_add_shader(NAME adam_update SOURCE adam.comp DEFINES UPDATE)
casg_add_shader(NAME adam_grads SOURCE adam.comp DEFINES GRADS)
# gemv_m<M>: products of M <= 8 rows with a [N,K] matrix.
casg_add_shader(NAME gemv_m1 SOURCE gemv.comp DEFINES TM=1u ROWS=8u)
casg_add_shader(NAME gemv_m2 SOURCE gemv.comp DEFINES TM=2u ROWS=8u)
casg_add_shader(NAME gemv_m4 SOURCE gemv.comp DEFINES TM=4u ROWS=4u)
casg_add_shader(NAME gemv_m8 SOURCE gemv.comp DEFINES TM=8u ROWS=4u)

casg_embed_shaders()
