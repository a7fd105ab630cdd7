"""The compile stage: the student's source built into a program on the engine, and what the
compiler, the linker and the program's interface say, in plain words with the student's line
numbers; and which of the shader's uniforms the program sets."""

from __future__ import annotations

import difflib
import re

from grader.engine.host import LightUniforms
from grader.engine.protocol import CompiledProgram, Interface, ShaderBuildError
from grader.engine.scene import ShaderNames
from grader.report.records import CompileResult, Finding

_VERSION = re.compile(r"^\s*#\s*version\s+(\d+)", re.MULTILINE)


def explain_build_error(source: str, error: ShaderBuildError) -> CompileResult:
    """A compile or link failure with the compiler's words, the student's line numbers and
    their lines, and a sentence in plain words for the interface mistakes students make."""
    lines = source.splitlines()
    errors = []
    for message in error.messages:
        text = lines[message.line - 1].strip() if message.line and 0 < message.line <= len(lines) else ""
        errors.append({"line": message.line, "message": message.text, "text": text})
    return CompileResult(ok=False, log=error.log, explanation=_explain(source, error.log), errors=errors)


def _explain(source: str, log: str) -> str:
    version = _VERSION.search(source)
    if version is None:
        return (
            "The shader has no '#version 330 core' line. It must be the first line: without it "
            "the compiler reads the shader as GLSL 1.10, where 'in' and 'out' do not exist."
        )
    if version.group(1) != "330" and "version" in log.lower():
        return (
            f"The shader asks for '#version {version.group(1)}'; the lab's shaders are '#version 330 core'."
        )
    if "fcolor" in log and "declared as type" in log:
        return (
            "'fcolor' has the wrong type. The fragment shader reads 'in vec3 fcolor', so the "
            "vertex shader must declare 'out vec3 fcolor;'."
        )
    if "varying fcolor undeclared" in log or ("fcolor" in log and "no matching output" in log):
        return (
            "The vertex shader has no 'out vec3 fcolor'. The fragment shader reads 'in vec3 "
            "fcolor', so declare 'out vec3 fcolor;' and write the vertex's colour to it."
        )
    if "gl_Position" in log:
        return "The shader must write gl_Position = proj * view * TG * vec4(vertex, 1.0)."
    return ""


def interface_findings(interface: Interface, names: ShaderNames, set_uniforms: set[str]) -> list[Finding]:
    """What the shader reads that the program does not provide, in the lab's words."""
    findings = []
    provided = names.attributes
    for name, dim in interface.attributes.items():
        if name.startswith("gl_"):
            continue
        if name not in provided:
            close = difflib.get_close_matches(name, list(provided), n=1)
            hint = f" Did you mean '{close[0]}'?" if close else ""
            findings.append(
                Finding(
                    "unknown_attribute",
                    f"The shader reads the attribute '{name}', which the program does not provide (it "
                    f"stays 0). The program provides: {', '.join(provided)}.{hint}",
                )
            )
        elif dim != provided[name] or interface.attribute_types.get(name) != "f":
            expected = "float" if provided[name] == 1 else f"vec{provided[name]}"
            findings.append(
                Finding(
                    "attribute_type",
                    f"The attribute '{name}' must be declared 'in {expected} {name};' as in the skeleton.",
                )
            )
    if "vertex" not in interface.attributes:
        findings.append(
            Finding(
                "unused_attribute",
                "The shader never reads the attribute 'vertex': gl_Position must be "
                "proj * view * TG * vec4(vertex, 1.0).",
            )
        )
    for name in sorted(set(interface.uniforms) - set_uniforms):
        findings.append(
            Finding(
                "unset_uniform",
                f"The uniform '{name}' is not one the program sets (or not with the type it has), "
                "so it stays 0. The program sets mat4 proj, view and TG, mat3 NormalMatrix, and the "
                "light uniforms as vec3 (posFocus, colorFocus or colFocus, llumAmbient); give other "
                "names in the widget's uniform_names.",
            )
        )
    return findings


def set_uniforms(program: CompiledProgram, names: ShaderNames, lights: LightUniforms) -> set[str]:
    """The shader's uniforms the program sets: by name, and declared with the right type."""
    wanted = {"proj": (16,), "view": (16,), "TG": (16,)}
    wanted.update((n, (9, 16)) for n in names.normal_matrix)
    wanted.update((n, (3, 4)) for n in (lights.position, lights.color, lights.ambient) if n)
    interface = program.interface
    return {
        n
        for n, sizes in wanted.items()
        if interface.uniforms.get(n) in sizes and interface.uniform_arrays.get(n, 1) == 1
    }
