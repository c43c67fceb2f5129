"""Model files as hostile input, what they hold: a MARKER planted in every file a model
file reaches (the model file, an SDFormat include, an included folder's model.config, a
mesh, a package.xml, a xacro include, a YAML file xacro loads) never reaches the output,
whichever parser (SDFormat, tinyxml2, Drake's URDF parser, xacro, a mesh reader) quotes
it; and bytes that are not UTF-8, in any of those files, are refused naming the file.
Each refusal: exit 2, one line, no traceback, nothing written, within
hostile_files.TIME_LIMIT_S (``hostile_files.refused``)."""

import pytest

from hostile_files import (
    FIELDS, MARKER, MARKER_PART, SDF, URDF, replaced, refused, scenario_file,
    sdf_including, simulate_argv, write)
from drake_aerial.cli import main

XACRO = '<?xml version="1.0"?>\n<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r">'
INCLUDE_XACRO = XACRO + '<xacro:include filename="inc.xacro"/></robot>'
#: The tip's sphere as a collision mesh (read when the scenario has contact: a wall).
COLLISION = ('</link>\n  <joint name="end_effector_weld"',
             '<collision><geometry><mesh filename="tip.{ext}"/></geometry></collision>'
             '</link>\n  <joint name="end_effector_weld"')
WALL = ", environment: {walls: [{position: [3, 0, 0]}]}"


def _with_collision_mesh(ext: str) -> str:
    return replaced(COLLISION[0], COLLISION[1].format(ext=ext))


def _in_mass(kind: str, planted: str) -> str:
    if kind == "sdf":
        return replaced("<mass>1.5</mass>", planted, SDF)
    return replaced('<mass value="1.5"/>', planted)


#: (the files, the model file the scenario names, scenario extra, what the line says):
#: MARKER in each place a parser could quote it from.
PLANTED = {
    "model_file_not_xml": ({"arm.urdf": f"{MARKER} is not XML\n"}, "arm.urdf", "",
                           "arm.urdf:1: not well-formed XML"),
    "sdf_root_element": ({"arm.sdf": f"<?xml version='1.0'?><{MARKER}/>\n"}, "arm.sdf", "",
                         "arm.sdf"),
    "urdf_root_element": ({"arm.urdf": f"<?xml version='1.0'?><{MARKER}/>\n"}, "arm.urdf",
                          "", "does not contain a robot tag"),
    "sdf_unknown_element": ({"arm.sdf": _in_mass("sdf", f"<mass>1.5</mass><{MARKER}/>")},
                            "arm.sdf", "", "not defined in SDF"),
    "sdf_element_value": ({"arm.sdf": _in_mass("sdf", f"<mass>{MARKER}</mass>")}, "arm.sdf",
                          "", "Error reading element <mass>"),
    "urdf_attribute_value": ({"arm.urdf": _in_mass("urdf", f'<mass value="{MARKER}"/>')},
                             "arm.urdf", "", "Expected single value for attribute 'value'"),
    "urdf_joint_type": ({"arm.urdf": replaced('<joint name="joint2" type="revolute">',
                                              f'<joint name="joint2" type="{MARKER}">')},
                        "arm.urdf", "", "has unrecognized type"),
    "sdf_joint_type": ({"arm.sdf": replaced('<joint name="joint2" type="revolute">',
                                            f'<joint name="joint2" type="{MARKER}">', SDF)},
                       "arm.sdf", "", "Joint type of"),
    "include_not_xml": ({"inc.sdf": f"{MARKER} is not XML\n",
                         "arm.sdf": sdf_including("inc.sdf")}, "arm.sdf", "",
                        "/inc.sdf:1: not well-formed XML"),
    "include_root_element": ({"inc.sdf": f"<?xml version='1.0'?><{MARKER}/>\n",
                              "arm.sdf": sdf_including("inc.sdf")}, "arm.sdf", "",
                             "arm.sdf"),
    "include_unknown_element": ({"inc.sdf": _in_mass("sdf", f"<mass>1.5</mass><{MARKER}/>"),
                                 "arm.sdf": sdf_including("inc.sdf")}, "arm.sdf", "",
                                "not defined in SDF"),
    "model_config_element": ({"inc/model.config": f"<{MARKER}/>\n", "inc/model.sdf": SDF,
                              "arm.sdf": sdf_including("inc")}, "arm.sdf", "",
                             "model.config"),
    "model_config_not_xml": ({"inc/model.config": f"{MARKER} is not XML\n",
                              "inc/model.sdf": SDF, "arm.sdf": sdf_including("inc")},
                             "arm.sdf", "", "model.config:1: not well-formed XML"),
    "model_config_names_a_missing_file": (
        {"inc/model.config": f"<model><sdf version='1.9'>{MARKER}.sdf</sdf></model>",
         "arm.sdf": sdf_including("inc")}, "arm.sdf", "",
        "the file its model.config names): cannot be read"),
    "obj_mesh_face": ({"tip.obj": f"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 {MARKER}\n",
                       "arm.urdf": _with_collision_mesh("obj")}, "arm.urdf", WALL, "tip.obj"),
    "obj_mesh_no_object": ({"tip.obj": f"{MARKER}\nv 0 0 0\n",
                            "arm.urdf": _with_collision_mesh("obj")}, "arm.urdf", WALL,
                           "tip.obj"),
    "vtk_mesh": ({"tip.vtk": f"# vtk DataFile Version 2.0\n{MARKER}\nASCII\nDATASET {MARKER}\n",
                  "arm.urdf": _with_collision_mesh("vtk")}, "arm.urdf", WALL, "arm.urdf"),
    "gltf_mesh": ({"tip.gltf": '{"asset": {"version": "2.0"}, "%s": 1}' % MARKER,
                   "arm.urdf": _with_collision_mesh("gltf")}, "arm.urdf", WALL, "arm.urdf"),
    "package_xml_not_xml": ({"package.xml": f"{MARKER} is not XML\n", "arm.urdf": URDF},
                            "arm.urdf", "", "package.xml:1: not well-formed XML"),
    "package_xml_root_element": ({"package.xml": f"<{MARKER}><name>p</name></{MARKER}>",
                                  "arm.urdf": URDF}, "arm.urdf", "",
                                 "not a package.xml (its root element is not <package>)"),
    "package_path_package_xml": ({"pp/sub/package.xml": f"<{MARKER}/>", "arm.urdf": URDF},
                                 "arm.urdf", "", "not a package.xml"),
    "xacro_undefined_name": ({"arm.urdf.xacro": XACRO + f'<link name="${{{MARKER}}}"/></robot>'},
                             "arm.urdf.xacro", "", "is not defined"),
    "xacro_unknown_macro": ({"arm.urdf.xacro": XACRO + f"<xacro:{MARKER}/></robot>"},
                            "arm.urdf.xacro", "", "unknown macro name"),
    "xacro_dotted_attribute": ({"arm.urdf.xacro": XACRO + '<xacro:property name="v" value='
                                f'"${{dict(a=1)}}"/><link name="${{v.{MARKER}}}"/></robot>'},
                               "arm.urdf.xacro", "", "has no attribute"),
    "xacro_float_of_a_value": ({"arm.urdf.xacro": XACRO + f'<xacro:property name="v" value='
                                f'"{MARKER}"/><link name="${{float(v)}}"/></robot>'},
                               "arm.urdf.xacro", "", "could not convert string to float"),
    "xacro_include_not_xml": ({"inc.xacro": f"{MARKER} is not XML",
                               "arm.urdf.xacro": INCLUDE_XACRO}, "arm.urdf.xacro", "",
                              "xacro: included file inc.xacro:1: not well-formed XML"),
    "xacro_include_expression": (
        {"inc.xacro": "<robot xmlns:xacro='http://www.ros.org/wiki/xacro'><link name="
                      f"'${{{MARKER}}}'/></robot>", "arm.urdf.xacro": INCLUDE_XACRO},
        "arm.urdf.xacro", "", "is not defined"),
    "xacro_yaml_key": ({"p.yaml": f"{MARKER}: 1\n", "arm.urdf.xacro": XACRO +
                        '<xacro:property name="y" value="${xacro.load_yaml(\'p.yaml\')}"/>'
                        '<link name="${y[\'k\']}"/></robot>'}, "arm.urdf.xacro", "",
                       "has no key"),
}


@pytest.mark.parametrize("case", sorted(PLANTED))
def test_no_byte_of_a_planted_marker_is_printed(tmp_path, capfd, case):
    files, model, extra, message = PLANTED[case]
    write(tmp_path, files)
    fields = FIELDS + (", package_paths: [pp]" if "pp/sub/package.xml" in files else "")
    scenarios = scenario_file(tmp_path, model, fields=fields, extra=extra)
    refused(capfd, simulate_argv(scenarios, tmp_path / "out"), tmp_path, message=message)


def test_meshes_that_are_only_drawn_are_never_quoted(tmp_path, capfd):
    # Visual meshes of garbage (no collision: the run never reads them) and an .obj that
    # names a material file: the run goes on, and prints nothing of them.
    visual = ('<mesh filename="tip.obj"/></geometry></visual><visual><geometry>'
              '<mesh filename="tip.stl"/></geometry></visual><visual><geometry>'
              '<mesh filename="tip.vtk"/>')
    write(tmp_path, {"arm.urdf": replaced('<sphere radius="0.015"/>', visual),
                     "tip.obj": f"mtllib {MARKER}.mtl\nusemtl {MARKER}\nv 0 0 0\n{MARKER}\n",
                     "tip.stl": f"solid {MARKER}\n", "tip.vtk": f"{MARKER}\n"})
    scenarios = scenario_file(tmp_path, "arm.urdf", extra=", controller: {k_xi: 5.0}")
    assert main(simulate_argv(scenarios, tmp_path / "out")) == 0
    captured = capfd.readouterr()
    assert MARKER_PART not in (captured.out + captured.err).lower()
    assert (tmp_path / "out" / "metrics.json").is_file()


# ----- bytes that are not UTF-8 ---------------------------------------------------------
BAD = b"\xff\xfe"
#: (the files, the model file, what the line says: the file and its line).
NOT_UTF8 = {
    "link_name": ({"arm.urdf": URDF.encode().replace(b'"link1"', b'"link1' + BAD + b'"')},
                  "arm.urdf", "model file arm.urdf:25: not UTF-8 text (byte 0xff"),
    "include": ({"inc.sdf": SDF.encode().replace(b'name="link1"', b'name="l' + BAD + b'"'),
                 "arm.sdf": sdf_including("inc.sdf")}, "arm.sdf",
                "/inc.sdf:20: not UTF-8 text"),
    "include_comment": ({"inc.sdf": SDF.encode().replace(b"<sdf ",
                                                         b"<!-- " + BAD + b" -->\n<sdf "),
                         "arm.sdf": sdf_including("inc.sdf")}, "arm.sdf",
                        "/inc.sdf:3: not UTF-8 text"),
    "model_config": ({"inc/model.config": b"<model><name>x" + BAD + b"</name>"
                                          b"<sdf version='1.9'>model.sdf</sdf></model>",
                      "inc/model.sdf": SDF, "arm.sdf": sdf_including("inc")}, "arm.sdf",
                     "/inc/model.config:1: not UTF-8 text"),
    "package_xml": ({"package.xml": b"<package format='2'><name>p" + BAD + b"</name></package>",
                     "arm.urdf": URDF}, "arm.urdf", "package.xml:1: not UTF-8 text"),
    "xacro_file": ({"arm.urdf.xacro": URDF.encode().replace(b'"link1"', b'"l' + BAD + b'"')},
                   "arm.urdf.xacro", "model file arm.urdf.xacro:25: not UTF-8 text"),
    "xacro_include": ({"inc.xacro": b"<robot xmlns:xacro='http://www.ros.org/wiki/xacro'>"
                                    b"<link name='a" + BAD + b"'/></robot>",
                       "arm.urdf.xacro": INCLUDE_XACRO}, "arm.urdf.xacro",
                      "xacro: included file inc.xacro:1: not UTF-8 text"),
}


@pytest.mark.parametrize("case", sorted(NOT_UTF8))
def test_bytes_that_are_not_utf8_are_refused_naming_the_file(tmp_path, capfd, case):
    files, model, message = NOT_UTF8[case]
    write(tmp_path, files)
    scenarios = scenario_file(tmp_path, model)
    refused(capfd, simulate_argv(scenarios, tmp_path / "out"), tmp_path, message=message)
