<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>ShipMesh</name>
  <description>Turns a ship structure modelled in FreeCAD (plates, webs, stiffeners, openings)
    into a class-compliant quad-dominant shell mesh with Gmsh, without blocking the GUI, and shows
    the elements a person must still idealise.</description>
  <version>0.1.0</version>
  <date>2026-12-13</date>
  <maintainer email="shipmesh@example.org">freecad-shipmesh contributors</maintainer>
  <license>LGPL-2.1-or-later</license>
  <url type="repository" branch="main">https://github.com/freecad-shipmesh/freecad-shipmesh</url>
  <url type="bugtracker">https://github.com/freecad-shipmesh/freecad-shipmesh/issues</url>
  <icon>resources/icons/ShipMesh_Workbench.svg</icon>
  <depend type="python">gmsh</depend>
  <depend type="python">numpy</depend>
  <tag>mesh</tag>
  <tag>FEM</tag>
  <tag>ship</tag>
  <tag>gmsh</tag>
  <content>
    <workbench>
      <name>ShipMesh</name>
      <classname>ShipMeshWorkbench</classname>
      <subdirectory>./</subdirectory>
      <icon>resources/icons/ShipMesh_Workbench.svg</icon>
      <freecadmin>0.20.0</freecadmin>
    </workbench>
  </content>
</package>
