// A CT (or any scalar) volume read from a medical image file with VTK's readers, in the CT frame.
//
// The CT frame is the frame of the file's physical coordinates (scanner / patient coordinates as
// the file states them), converted to metres. Voxel (i, j, k) has its centre at
//   p_in_ct = origin_m + direction * (spacing_m .* (i, j, k)).
// Values are stored x fastest, then y, then z (VTK's and the files' order), as float (for CT:
// Hounsfield units, unscaled by any rescale slope the reader applies).
//
// Supported files (all read by VTK 9.1's readers, no parser of our own):
//   .mha / .mhd          MetaImage (vtkMetaImageReader; the direction is not given by the reader,
//                        identity is used: issue-16 data sets have none)
//   .nii / .nii.gz       NIfTI-1/2 (vtkNIFTIImageReader; the q-form, else the s-form, gives the
//                        direction and origin)
//   .nrrd / .nhdr        NRRD (vtkNrrdReader; direction identity)
//   a folder of .dcm     one DICOM series (vtkDICOMImageReader; direction identity, i.e. the
//                        volume is in its image axes, origin the first slice's position)
// Files are in millimetres, as these formats are; the volume here is in metres.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace tp {

struct CtVolume {
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();           // voxels along i, j, k
  Eigen::Vector3d spacing_m = Eigen::Vector3d::Ones();      // voxel size, metres, all > 0
  Eigen::Vector3d origin_m = Eigen::Vector3d::Zero();       // centre of voxel (0,0,0), CT frame
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();  // columns: index axes in the CT frame
  std::vector<float> values;                                // dims.prod() values, i fastest
  std::string source;                                       // the file it was read from

  std::size_t NumVoxels() const { return static_cast<std::size_t>(dims.x()) * dims.y() * dims.z(); }
  float At(int i, int j, int k) const {
    return values[(static_cast<std::size_t>(k) * dims.y() + j) * dims.x() + i];
  }
  Eigen::Vector3d CtFromIndex(const Eigen::Vector3d& ijk) const {
    return origin_m + direction * spacing_m.cwiseProduct(ijk);
  }
  // Throws tp::InputError naming `source` and the field: dims < 1, spacing not > 0 or not finite,
  // values.size() != dims.prod(), a direction that is not a rotation (orthonormal, det +1 or -1).
  void Check() const;
};

// Reads `path` (a file, or a folder holding one DICOM series) with the VTK reader its extension
// selects. Throws tp::InputError naming the file and the field at fault: an unknown extension, a
// file that cannot be opened, a header whose dimensions do not match the data size (MetaImage
// `DimSize`, NIfTI `dim`, NRRD `sizes`: "expects N bytes, the file holds M"), a non-positive
// spacing (`ElementSpacing`, `pixdim`, `spacings`), and any error VTK's reader reports (its message
// is quoted).
CtVolume ReadCtVolume(const std::string& path);

// Writes `volume` as MetaImage (.mha, int16 when all values are integers in range, else float,
// zlib-compressed when `compress`), through vtkMetaImageWriter. For tests and the CT fetch script.
void WriteCtVolumeMha(const CtVolume& volume, const std::string& path, bool compress = true);

}  // namespace tp
