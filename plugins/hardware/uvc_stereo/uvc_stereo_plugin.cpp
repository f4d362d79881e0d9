// uvc_stereo: a pair of UVC cameras, one side-by-side UVC device, or image
// sequences, rectified from a handeye-calibrate file. Parameters in
// docs/cameras.md; the component in uvc_camera.hpp.
#include "handeye/plugin.hpp"
#include "uvc_camera.hpp"

HANDEYE_PLUGIN(hardware, handeye::camera::UvcStereo, "uvc_stereo", "0.1.0")
