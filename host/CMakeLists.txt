# The vision server. Host-only dependencies are found here so that a
# controller-only build (VVS_BUILD_HOST=OFF) never looks for them.
find_package(OpenCVModules 4.6 REQUIRED COMPONENTS core imgproc calib3d imgcodecs videoio highgui
             aruco)
pkg_check_modules(EPOXY REQUIRED IMPORTED_TARGET epoxy)
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
find_package(assimp REQUIRED)

# Camera model: stereo calibration (OpenCV FileStorage), pinhole, undistortion.
add_library(vvs_camera camera/stereo_calibration.cpp camera/undistort.cpp)
target_include_directories(vvs_camera PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vvs_camera PUBLIC OpenCV::core Eigen3::Eigen
                                 PRIVATE OpenCV::imgproc OpenCV::calib3d vvs_warnings)

# Parts: meshes (assimp) and their description files.
add_library(vvs_parts parts/part_model.cpp)
target_include_directories(vvs_parts PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vvs_parts PUBLIC OpenCV::core Eigen3::Eigen
                                PRIVATE vvs_common assimp::assimp OpenCV::imgcodecs OpenCV::imgproc
                                        vvs_warnings)

# The PBVS law (1)-(2), pure math on Eigen, and the taught-pose file.
add_library(vvs_pbvs pbvs/pbvs_law.cpp pbvs/part_velocity.cpp pbvs/taught_pose.cpp)
target_include_directories(vvs_pbvs PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vvs_pbvs PUBLIC Eigen3::Eigen PRIVATE vvs_common vvs_warnings)


# Headless OpenGL 4.5 core through EGL (device platform, else Mesa surfaceless); GL
# entry points from libepoxy. Host build only: the RT box has no OpenGL.
add_library(vvs_render render/gl_context.cpp render/gl_check.cpp)
target_include_directories(vvs_render PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vvs_render PUBLIC PkgConfig::EPOXY PkgConfig::EGL spdlog::spdlog
                                 PRIVATE vvs_warnings)

# Rendering parts for a calibrated camera (intensity, depth, mask).
add_library(vvs_part_renderer render/part_renderer.cpp render/ssd_kernel.cpp render/gl_program.cpp
                              render/partial_sums.cpp render/gpu_image.cpp
                              render/normal_equations_kernel.cpp render/async_readback.cpp)
target_link_libraries(vvs_part_renderer PUBLIC vvs_render vvs_camera vvs_parts
                                        PRIVATE OpenCV::imgproc vvs_warnings)

add_executable(vvs-render render/vvs_render_main.cpp)
target_link_libraries(vvs-render PRIVATE vvs_part_renderer CLI11::CLI11 OpenCV::imgcodecs
                                         OpenCV::imgproc vvs_warnings)

add_executable(vvs-gl-info render/vvs_gl_info_main.cpp)
target_link_libraries(vvs-gl-info PRIVATE vvs_render CLI11::CLI11 vvs_warnings)

# The recorded stereo sequence format (docs/sequences.md): what capture replays
# and the synthetic generator writes.
add_library(vvs_sequence capture/sequence.cpp)
target_link_libraries(vvs_sequence PUBLIC vvs_camera
                                   PRIVATE vvs_common OpenCV::imgcodecs vvs_warnings)

# Synthetic stereo sequences with ground truth, on the renderer.
add_library(vvs_synth synth/motion.cpp synth/stereo_scene.cpp synth/generator.cpp
                      synth/cao_writer.cpp)
target_link_libraries(vvs_synth PUBLIC vvs_sequence vvs_part_renderer vvs_camera
                                PRIVATE vvs_common OpenCV::imgcodecs OpenCV::imgproc vvs_warnings)

add_executable(vvs-synth synth/vvs_synth_main.cpp)
target_compile_definitions(vvs-synth PRIVATE VVS_SOURCE_MODELS="${PROJECT_SOURCE_DIR}/hw/models")
target_link_libraries(vvs-synth PRIVATE vvs_synth CLI11::CLI11 vvs_warnings)

# Pose estimation: the paper's estimators, ours, and their reports.
add_library(vvs_estimate estimate/track_report.cpp estimate/photometric_tracker.cpp
                         estimate/make_estimator.cpp estimate/paper_math.cpp estimate/paper_vvs.cpp)
target_link_libraries(vvs_estimate PUBLIC vvs_sequence vvs_part_renderer vvs_common Eigen3::Eigen
                                   PRIVATE OpenCV::imgproc vvs_warnings)

add_executable(vvs-track estimate/vvs_track_main.cpp)
target_link_libraries(vvs-track PRIVATE vvs_estimate CLI11::CLI11 vvs_warnings)

# Camera sources: OpenCV VideoCapture, recorded sequences, pairing by time.
add_library(vvs_capture capture/stereo_pairer.cpp capture/sequence_source.cpp
                        capture/video_capture_source.cpp capture/shm_source.cpp)
target_link_libraries(vvs_capture PUBLIC vvs_sequence vvs_shm_frames OpenCV::core OpenCV::videoio
                                  PRIVATE vvs_common OpenCV::imgproc vvs_warnings)

# The vision server's pipeline: set-up, the quality gate, the controller link,
# per-frame logs, overlay, teaching.
add_library(vvs_server server/servo_gate.cpp server/controller_link.cpp server/vision_setup.cpp
                       server/frame_log.cpp server/frame_step.cpp server/overlay.cpp
                       server/vision_pipeline.cpp
                       server/teach.cpp)
target_link_libraries(vvs_server PUBLIC vvs_host vvs_capture vvs_estimate vvs_pbvs
                                 PRIVATE vvs_common spdlog::spdlog OpenCV::imgproc
                                         OpenCV::imgcodecs OpenCV::highgui vvs_warnings)

add_executable(vision-server server/vision_server_main.cpp)
target_link_libraries(vision-server PRIVATE vvs_server vvs_host CLI11::CLI11 spdlog::spdlog
                                            vvs_warnings)

# A recorded sequence as shared-memory camera frames (bring-up and tests).
add_executable(vvs-shm-play capture/vvs_shm_play_main.cpp)
target_link_libraries(vvs-shm-play PRIVATE vvs_sequence vvs_shm_frames vvs_common CLI11::CLI11
                                           vvs_warnings)

# Calibration tools: boards (chessboard, ChArUco), stereo calibration,
# eye-to-hand calibration (camera to robot base), synthetic board images.
add_library(vvs_calib calib/board.cpp calib/board_renderer.cpp calib/synthetic_views.cpp
                     calib/stereo_calibrate.cpp calib/robot_poses.cpp calib/hand_eye.cpp
                     calib/camera_to_base.cpp calib/view_files.cpp)
target_link_libraries(vvs_calib PUBLIC vvs_camera OpenCV::core Eigen3::Eigen
                                PRIVATE vvs_common OpenCV::aruco OpenCV::calib3d OpenCV::imgproc
                                        OpenCV::imgcodecs vvs_warnings)

# vision-server's configuration (it reads the camera-to-base file vvs-calibrate writes).
add_library(vvs_host server/host_config.cpp)
target_link_libraries(vvs_host PUBLIC vvs_transport vvs_pbvs vvs_estimate PRIVATE vvs_common vvs_calib vvs_warnings)

add_executable(vvs-calibrate calib/vvs_calibrate_main.cpp)
target_link_libraries(vvs-calibrate PRIVATE vvs_calib CLI11::CLI11 OpenCV::imgcodecs vvs_warnings)
