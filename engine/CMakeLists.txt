# engine/: the radiance-field engine every method trains with (SPEC 5), in three layers:
#   field/    the representation and its rendering (encodings, MLPs, occupancy, marching,
#             compositing, renderer) and the patch ray batches drawn from images;
#   blur/     the blur formation models of the native baselines (BAD-NeRF's camera trajectory
#             with virtual cameras, Deblur-NeRF's deformable sparse kernel), which the trainer
#             batches with the plain rays in one pass;
#   trainer/  options, presets, checkpoints, telemetry, the training loop and its hooks.
# wsnerf_engine (what other folders link) carries all three.
add_subdirectory(field)
add_subdirectory(blur)
add_subdirectory(trainer)
add_library(wsnerf_engine INTERFACE)
target_link_libraries(wsnerf_engine INTERFACE wsnerf_field wsnerf_blur wsnerf_trainer)
