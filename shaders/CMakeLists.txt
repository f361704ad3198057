# Every kernel variant the runtime can load, by name. Each shaders/<name>.comp is compiled as
# kernel <name>; variants of one source differ only by -D defines and are listed below.
# A shader that does not compile fails the build.
file(GLOB comp_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.comp)
foreach(src ${comp_sources})
  get_filename_component(name ${src} NAME_WE)
  casg_add_shader(NAME ${name} SOURCE ${name}.comp)
endforeach()

# Variants.
# gemm: scalar columns, 16 x 8 per lane. gemm_v4: vec4 columns, rows x groups vec4s per lane
# (constants 1 and 2, a tuned choice); _texels: B read through a texel buffer.
# _ta: A stored [K,M] (weight gradients); _tb: B stored [N,K].
casg_add_shader(NAME gemm_v4 SOURCE gemm.comp DEFINES VEC4)
casg_add_shader(NAME gemm_v4_texels SOURCE gemm.comp DEFINES VEC4 TEXELS)
casg_add_shader(NAME gemm_ta SOURCE gemm.comp DEFINES TRANS_A)
casg_add_shader(NAME gemm_ta_v4 SOURCE gemm.comp DEFINES TRANS_A VEC4)
casg_add_shader(NAME gemm_tb SOURCE gemm.comp DEFINES TRANS_B)
# gemm_tiled: the same products in shared-memory 64 x 64 tiles (discrete GPUs); _ta and _tb as above.
casg_add_shader(NAME gemm_tiled_ta SOURCE gemm_tiled.comp DEFINES TRANS_A)
casg_add_shader(NAME gemm_tiled_tb SOURCE gemm_tiled.comp DEFINES TRANS_B)
# adam_update: the parameter update (mode 0); adam_grads: gradient clipping and zeroing (modes 1, 2).
casg_add_shader(NAME adam_update SOURCE adam.comp DEFINES UPDATE)
casg_add_shader(NAME adam_grads SOURCE adam.comp DEFINES GRADS)
# mdn_nll: the mixture-density NLL's per-component pass; _rows its per-row log-sum-exp, _grad
# its gradient (kernels/mdn.hpp).
casg_add_shader(NAME mdn_nll_rows SOURCE mdn_nll.comp DEFINES ROWS)
casg_add_shader(NAME mdn_nll_grad SOURCE mdn_nll.comp DEFINES GRAD)
# softmax_xent_grad: the cross-entropy's rows with their gradient (kernels/softmax_xent.hpp).
casg_add_shader(NAME softmax_xent_grad SOURCE softmax_xent.comp DEFINES GRAD)
# gemv_m<M>: products of M <= 8 rows with a [N,K] matrix; gemv_<format>_m<M> the same on f16 or
# q8 weights (kernels/weight_format.hpp); _texels: the matrix read through a texel buffer.
foreach(m 1 2 4 8)
  casg_add_shader(NAME gemv_m${m} SOURCE gemv.comp DEFINES TM=${m}u)
  casg_add_shader(NAME gemv_texels_m${m} SOURCE gemv.comp DEFINES TM=${m}u TEXELS)
  foreach(format f16 q8)
    string(TOUPPER ${format} define)
    casg_add_shader(NAME gemv_${format}_m${m} SOURCE gemv_packed.comp DEFINES ${define} TM=${m}u)
    casg_add_shader(NAME gemv_${format}_texels_m${m} SOURCE gemv_packed.comp
                    DEFINES ${define} TM=${m}u TEXELS)
  endforeach()
endforeach()

casg_embed_shaders()
