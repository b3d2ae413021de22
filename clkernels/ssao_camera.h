// The SSAO camera record: CAM_N floats that the camera fit (ssao_camera.cl) writes and the
// SSAO kernels (ssao.cl) read, one per call, in a device buffer. gpgpu_fx/effects/camera.py
// reads these offsets from this file, so the layout is written once.
#ifndef GFX_SSAO_CAMERA_H
#define GFX_SSAO_CAMERA_H

// rotation rows (9 floats, row-major), input space -> canonical view space (camera at the
// origin looking down +z, x right, y down); a reflection when the input's axes are
// flipped (y up, -z forward), which keeps every distance and angle AO depends on
#define CAM_ROT 0
// translation (3 floats), input space -> view space
#define CAM_TRANS 9
// pinhole intrinsics of the full-resolution image: fx, fy, cx, cy (pixels)
#define CAM_FULL 12
// the same for the half-resolution level (low-res pixel i sits on full-res pixel 2i)
#define CAM_HALF 16
// the largest foreground view depth
#define CAM_ZMAX 20
// fit status: 1 usable; 0 too few foreground pixels, -1 no variation across the image,
// -3 no focal length from world P and depth (the kernels write AO 1 unless 1)
#define CAM_STATUS 21
// floats in the record
#define CAM_N 24

#endif
