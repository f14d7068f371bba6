<?xml version="1.0"?>
<package format="3">
  <!-- Resolves package://drake_masonry_models/... to this directory (models/).
       Register with drake_masonry.scene.models.add_package(parser.package_map()). -->
  <name>drake_masonry_models</name>
  <version>0.1.0</version>
  <description>
    Robot, tool, brick and platform models of drake_masonry: URDF/SDF with primitive collision
    geometry built from published kinematic parameters, and Drake model directives (*.dmd.yaml).
  </description>
  <maintainer email="drake-masonry@example.invalid">drake_masonry maintainers</maintainer>
  <license>BSD-3-Clause</license>
</package>
