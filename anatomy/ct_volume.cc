#include "anatomy/ct_volume.h"

#include <vtkAbstractArray.h>
#include <vtkDICOMImageReader.h>
#include <vtkDataArray.h>
#include <vtkErrorCode.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkMetaImageReader.h>
#include <vtkMetaImageWriter.h>
#include <vtkNIFTIImageHeader.h>
#include <vtkNIFTIImageReader.h>
#include <vtkNew.h>
#include <vtkNrrdReader.h>
#include <vtkPointData.h>
#include <vtkShortArray.h>
#include <vtkSmartPointer.h>
#include <vtkStringOutputWindow.h>

#include <Eigen/LU>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>

#include "core/check.h"

namespace tp {
namespace {

namespace fs = std::filesystem;

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The header field names of each format, for messages.
struct FormatFields {
  const char* format;
  const char* dims;
  const char* spacing;
};

// Captures what VTK's readers print to the output window (they report errors there and leave an
// empty image) for the duration of one read; restores the previous window afterwards. Not
// thread-safe: VTK's output window is a process-wide singleton.
class CaptureVtkOutput {
 public:
  CaptureVtkOutput() : previous_(vtkOutputWindow::GetInstance()) {
    previous_->Register(nullptr);
    vtkOutputWindow::SetInstance(window_);
    // VTK's MetaIO (vtkMetaImageReader) reports a short data block on std::cerr only, with no
    // error code, and returns an image of the header's size: capture it too.
    previous_cerr_ = std::cerr.rdbuf(cerr_.rdbuf());
  }
  ~CaptureVtkOutput() {
    std::cerr.rdbuf(previous_cerr_);
    vtkOutputWindow::SetInstance(previous_);
    previous_->UnRegister(nullptr);
  }

  // What was printed on std::cerr, newlines folded to "; ", or "".
  std::string Cerr() const {
    std::string text = cerr_.str();
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    std::string out;
    for (char c : text) {
      if (c == '\n')
        out += "; ";
      else
        out += c;
    }
    return out;
  }
  CaptureVtkOutput(const CaptureVtkOutput&) = delete;
  CaptureVtkOutput& operator=(const CaptureVtkOutput&) = delete;

  // The first line with "ERROR" (VTK's error prefix), without VTK's object address; "" if none.
  std::string FirstError() const {
    const std::string text = window_->GetOutput();
    const std::size_t at = text.find("ERROR");
    if (at == std::string::npos) return "";
    std::string rest = text.substr(at);
    // VTK's format: "ERROR: In FILE, line N\nvtkClass (0x...): message\n\n".
    const std::size_t paren = rest.find("): ");
    if (paren != std::string::npos) rest = rest.substr(paren + 3);
    const std::size_t end = rest.find('\n');
    if (end != std::string::npos) rest = rest.substr(0, end);
    return rest;
  }

 private:
  vtkOutputWindow* previous_;
  vtkNew<vtkStringOutputWindow> window_;
  std::ostringstream cerr_;
  std::streambuf* previous_cerr_ = nullptr;
};

// VTK's MetaIO replaces a zero or negative ElementSpacing silently (the reader then reports a
// positive spacing), so the one header line is checked here before VTK reads the file. Only this
// line is looked at; the reading is VTK's.
void CheckMetaImageSpacing(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string key, eq;
    ls >> key >> eq;
    if (key == "ElementDataFile") return;  // the header ends here
    if ((key != "ElementSpacing" && key != "ElementSize") || eq != "=") continue;
    double v = 0;
    for (int a = 0; ls >> v; ++a) {
      TP_THROW_UNLESS(std::isfinite(v) && v > 0, path << ": MetaImage header field " << key << " = "
                                                      << line.substr(line.find('=') + 1)
                                                      << ": spacing must be positive (axis " << a
                                                      << ")");
    }
  }
}

}  // namespace

void CtVolume::Check() const {
  const std::string what = source.empty() ? std::string("volume") : source;
  TP_THROW_UNLESS(dims.minCoeff() >= 1,
                  what << ": dimensions " << dims.transpose() << " must all be at least 1");
  for (int a = 0; a < 3; ++a) {
    TP_THROW_UNLESS(std::isfinite(spacing_m[a]) && spacing_m[a] > 0,
                    what << ": spacing " << spacing_m.transpose() * 1e3
                         << " mm is not positive along axis " << a);
  }
  TP_THROW_UNLESS(values.size() == NumVoxels(), what << ": " << values.size() << " values for "
                                                     << dims.transpose() << " = " << NumVoxels()
                                                     << " voxels");
  const double orth = (direction.transpose() * direction - Eigen::Matrix3d::Identity()).norm();
  TP_THROW_UNLESS(orth < 1e-4 && std::abs(std::abs(direction.determinant()) - 1) < 1e-4,
                  what << ": direction matrix is not orthonormal (|R^T R - I| = " << orth << ")");
}

CtVolume ReadCtVolume(const std::string& path) {
  std::error_code ec;
  TP_THROW_UNLESS(fs::exists(path, ec), path << ": no such file or folder");
  const std::string lower = Lower(path);
  vtkSmartPointer<vtkImageReader2> reader;
  FormatFields fields{};
  vtkNIFTIImageReader* nifti = nullptr;
  if (fs::is_directory(path, ec)) {
    auto dicom = vtkSmartPointer<vtkDICOMImageReader>::New();
    dicom->SetDirectoryName(path.c_str());
    reader = dicom;
    fields = {"DICOM", "Rows/Columns/number of slices", "PixelSpacing/slice positions"};
  } else if (EndsWith(lower, ".mha") || EndsWith(lower, ".mhd")) {
    reader = vtkSmartPointer<vtkMetaImageReader>::New();
    fields = {"MetaImage", "DimSize", "ElementSpacing"};
  } else if (EndsWith(lower, ".nii") || EndsWith(lower, ".nii.gz")) {
    auto r = vtkSmartPointer<vtkNIFTIImageReader>::New();
    nifti = r.Get();
    reader = r;
    fields = {"NIfTI", "dim", "pixdim"};
  } else if (EndsWith(lower, ".nrrd") || EndsWith(lower, ".nhdr")) {
    reader = vtkSmartPointer<vtkNrrdReader>::New();
    fields = {"NRRD", "sizes", "spacings"};
  } else {
    TP_THROW(path << ": unknown volume format (expected .mha/.mhd MetaImage, .nii/.nii.gz NIfTI, "
                     ".nrrd/.nhdr NRRD, or a folder holding one DICOM series)");
  }
  if (!fs::is_directory(path, ec)) {
    TP_THROW_UNLESS(reader->CanReadFile(path.c_str()) != 0,
                    path << ": not a readable " << fields.format << " file (VTK's "
                         << reader->GetClassName() << " does not recognise its header)");
    reader->SetFileName(path.c_str());
  }

  if (std::string(fields.format) == "MetaImage") CheckMetaImageSpacing(path);
  if (nifti != nullptr) {
    // The NIfTI reader keeps the raw header: pixdim[1..3] as written (it uses their magnitude).
    nifti->UpdateInformation();
    if (vtkNIFTIImageHeader* h = nifti->GetNIFTIHeader(); h != nullptr) {
      for (int a = 1; a <= 3; ++a) {
        TP_THROW_UNLESS(h->GetPixDim(a) > 0, path << ": NIfTI header field pixdim[" << a
                                                  << "] = " << h->GetPixDim(a)
                                                  << ": spacing must be positive");
      }
    }
  }

  CaptureVtkOutput capture;
  // The header first: its dimensions and spacing, before any data is read.
  reader->UpdateInformation();
  int extent[6];
  reader->GetDataExtent(extent);
  const Eigen::Vector3i header_dims(extent[1] - extent[0] + 1, extent[3] - extent[2] + 1,
                                    extent[5] - extent[4] + 1);
  TP_THROW_UNLESS(capture.FirstError().empty() && header_dims.minCoeff() >= 1,
                  path << ": " << fields.format << " header could not be read (" << fields.dims
                       << " " << header_dims.transpose() << ")"
                       << (capture.FirstError().empty() ? "" : ": VTK: " + capture.FirstError()));
  const double* header_spacing = reader->GetDataSpacing();
  for (int a = 0; a < 3; ++a) {
    TP_THROW_UNLESS(std::isfinite(header_spacing[a]) && header_spacing[a] > 0,
                    path << ": " << fields.format << " header field " << fields.spacing << " = "
                         << header_spacing[0] << " " << header_spacing[1] << " "
                         << header_spacing[2] << ": spacing must be positive (axis " << a << ")");
  }

  reader->Update();
  vtkImageData* image = reader->GetOutput();
  std::string vtk_error = capture.FirstError();
  if (vtk_error.empty()) vtk_error = capture.Cerr();
  vtkDataArray* scalars = image != nullptr ? image->GetPointData()->GetScalars() : nullptr;
  const std::size_t expected =
      static_cast<std::size_t>(header_dims.x()) * header_dims.y() * header_dims.z();
  const std::size_t got =
      scalars != nullptr ? static_cast<std::size_t>(scalars->GetNumberOfTuples()) : 0;
  if (!vtk_error.empty() || reader->GetErrorCode() != vtkErrorCode::NoError || got != expected) {
    const int bytes = std::max(1, vtkAbstractArray::GetDataTypeSize(reader->GetDataScalarType()));
    const std::uintmax_t file_bytes = fs::is_regular_file(path, ec) ? fs::file_size(path, ec) : 0;
    TP_THROW(path << ": " << fields.format << " header field " << fields.dims << " = "
                  << header_dims.x() << " x " << header_dims.y() << " x " << header_dims.z()
                  << " expects " << expected << " voxels (" << expected * bytes
                  << " bytes of data), but the data could not be read"
                  << (file_bytes > 0
                          ? " (the file holds " + std::to_string(file_bytes) + " bytes in all)"
                          : std::string())
                  << (vtk_error.empty() ? std::string() : "; VTK: " + vtk_error)
                  << (got != expected && got > 0 ? "; read " + std::to_string(got) + " voxels"
                                                 : std::string()));
  }
  TP_THROW_UNLESS(scalars->GetNumberOfComponents() == 1,
                  path << ": " << scalars->GetNumberOfComponents()
                       << " components per voxel; a scalar volume has 1");

  CtVolume volume;
  volume.source = path;
  int dims[3];
  image->GetDimensions(dims);
  volume.dims = Eigen::Vector3i(dims[0], dims[1], dims[2]);
  const double* spacing = image->GetSpacing();
  const double* origin = image->GetOrigin();
  constexpr double kMetresPerMm = 1e-3;  // the formats' physical unit is the millimetre
  volume.spacing_m = Eigen::Vector3d(spacing[0], spacing[1], spacing[2]) * kMetresPerMm;
  Eigen::Vector3d origin_mm(origin[0], origin[1], origin[2]);
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();
  double slope = 1, intercept = 0;
  if (nifti != nullptr) {
    vtkMatrix4x4* m =
        nifti->GetQFormMatrix() != nullptr ? nifti->GetQFormMatrix() : nifti->GetSFormMatrix();
    if (m != nullptr) {
      Eigen::Matrix3d a;
      Eigen::Vector3d t;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) a(r, c) = m->GetElement(r, c);
        t[r] = m->GetElement(r, 3);
      }
      // The reader's matrices map its data coordinates (origin + spacing * index) to NIfTI world.
      direction = a;
      origin_mm = a * origin_mm + t;
    }
    if (nifti->GetRescaleSlope() != 0) {
      slope = nifti->GetRescaleSlope();
      intercept = nifti->GetRescaleIntercept();
    }
  }
  volume.origin_m = origin_mm * kMetresPerMm;
  volume.direction = direction;
  volume.values.resize(got);
  for (std::size_t n = 0; n < got; ++n) {
    volume.values[n] =
        static_cast<float>(scalars->GetComponent(static_cast<vtkIdType>(n), 0) * slope + intercept);
  }
  volume.Check();
  return volume;
}

void WriteCtVolumeMha(const CtVolume& volume, const std::string& path, bool compress) {
  volume.Check();
  vtkNew<vtkImageData> image;
  image->SetDimensions(volume.dims.x(), volume.dims.y(), volume.dims.z());
  constexpr double kMmPerMetre = 1e3;
  image->SetSpacing(volume.spacing_m.x() * kMmPerMetre, volume.spacing_m.y() * kMmPerMetre,
                    volume.spacing_m.z() * kMmPerMetre);
  image->SetOrigin(volume.origin_m.x() * kMmPerMetre, volume.origin_m.y() * kMmPerMetre,
                   volume.origin_m.z() * kMmPerMetre);
  const bool integral = std::all_of(volume.values.begin(), volume.values.end(), [](float v) {
    return v == std::round(v) && v >= std::numeric_limits<short>::min() &&
           v <= std::numeric_limits<short>::max();
  });
  if (integral) {
    vtkNew<vtkShortArray> a;
    a->SetNumberOfTuples(static_cast<vtkIdType>(volume.values.size()));
    for (std::size_t n = 0; n < volume.values.size(); ++n) {
      a->SetValue(static_cast<vtkIdType>(n), static_cast<short>(volume.values[n]));
    }
    image->GetPointData()->SetScalars(a);
  } else {
    vtkNew<vtkFloatArray> a;
    a->SetNumberOfTuples(static_cast<vtkIdType>(volume.values.size()));
    for (std::size_t n = 0; n < volume.values.size(); ++n) {
      a->SetValue(static_cast<vtkIdType>(n), volume.values[n]);
    }
    image->GetPointData()->SetScalars(a);
  }
  std::error_code ec;
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  CaptureVtkOutput capture;
  vtkNew<vtkMetaImageWriter> writer;
  writer->SetInputData(image);
  writer->SetFileName(path.c_str());
  writer->SetCompression(compress);
  writer->Write();
  TP_THROW_UNLESS(capture.FirstError().empty() && writer->GetErrorCode() == vtkErrorCode::NoError,
                  path << ": cannot write the MetaImage: " << capture.FirstError());
}

}  // namespace tp
