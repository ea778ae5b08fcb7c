"""DDS Security (SROS2) as the suite meets it (issue 15; findings in docs/security.md).

The PyPI wheels' Fast DDS is built without the security plugins: a node given
``ROS_SECURITY_ENABLE=true`` and a keystore must say so in one line and exit non-zero,
not with a traceback. Where the middleware has the plugins (a full ROS install), the
same keystore must keep a participant without credentials from seeing or calling the
services while an enrolled one can: that test runs there and is skipped here, with the
middleware's own words as the reason.

The keystore is laid out as ``ros2 security create_keystore`` / ``create_enclave`` lay
it out (one CA for identity and permissions, ECDSA P-256, signed governance and
permissions), made with the ``openssl`` command."""

from __future__ import annotations

import os
import shutil
import subprocess
import textwrap

import pytest

from _nodeutil import cli_argv, nodes  # noqa: F401  (nodes is a fixture)

SERVER_ENCLAVE = "/flexrbo/reliability_1"
CLIENT_ENCLAVE = "/flexrbo/client"

GOVERNANCE = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules><domain_rule>
    <domains><id_range><min>0</min><max>230</max></id_range></domains>
    <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
    <enable_join_access_control>true</enable_join_access_control>
    <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
    <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
    <rtps_protection_kind>SIGN</rtps_protection_kind>
    <topic_access_rules><topic_rule><topic_expression>*</topic_expression>
      <enable_discovery_protection>true</enable_discovery_protection>
      <enable_liveliness_protection>true</enable_liveliness_protection>
      <enable_read_access_control>true</enable_read_access_control>
      <enable_write_access_control>true</enable_write_access_control>
      <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
      <data_protection_kind>ENCRYPT</data_protection_kind>
    </topic_rule></topic_access_rules>
  </domain_rule></domain_access_rules>
</dds>
"""

PERMISSIONS = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions><grant name="{name}">
    <subject_name>CN={cn}</subject_name>
    <validity><not_before>2020-01-01T00:00:00</not_before><not_after>2040-01-01T00:00:00</not_after></validity>
    <allow_rule><domains><id_range><min>0</min><max>230</max></id_range></domains>
      <publish><topics><topic>*</topic></topics></publish>
      <subscribe><topics><topic>*</topic></topics></subscribe>
    </allow_rule>
    <default>DENY</default>
  </grant></permissions>
</dds>
"""


def _openssl(*args: str, cwd) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=60)


def make_keystore(root, enclaves) -> str:
    """A keystore at ``root`` with ``enclaves`` (absolute enclave names); returns its path."""
    if shutil.which("openssl") is None:
        pytest.skip("the openssl command is needed to make a test keystore")
    root = str(root)
    for d in ("public", "private", "enclaves"):
        os.makedirs(os.path.join(root, d), exist_ok=True)
    ca_key, ca_cert = "private/ca.key.pem", "public/ca.cert.pem"
    _openssl("ecparam", "-name", "prime256v1", "-genkey", "-noout", "-out", ca_key, cwd=root)
    _openssl("req", "-new", "-x509", "-sha256", "-days", "30", "-key", ca_key, "-out", ca_cert,
             "-subj", "/CN=flexrbo_test_ca", cwd=root)
    with open(os.path.join(root, "enclaves", "governance.xml"), "w") as f:
        f.write(GOVERNANCE)
    _openssl("smime", "-sign", "-text", "-in", "enclaves/governance.xml", "-out", "enclaves/governance.p7s",
             "-signer", ca_cert, "-inkey", ca_key, cwd=root)
    for name in enclaves:
        d = os.path.join("enclaves", name.strip("/"))
        os.makedirs(os.path.join(root, d), exist_ok=True)
        cn = name.strip("/").replace("/", "_")
        _openssl("ecparam", "-name", "prime256v1", "-genkey", "-noout", "-out", f"{d}/key.pem", cwd=root)
        _openssl("req", "-new", "-sha256", "-key", f"{d}/key.pem", "-out", f"{d}/req.pem", "-subj", f"/CN={cn}",
                 cwd=root)
        _openssl("x509", "-req", "-sha256", "-days", "30", "-in", f"{d}/req.pem", "-CA", ca_cert, "-CAkey", ca_key,
                 "-CAcreateserial", "-out", f"{d}/cert.pem", cwd=root)
        with open(os.path.join(root, d, "permissions.xml"), "w") as f:
            f.write(textwrap.dedent(PERMISSIONS.format(name=name, cn=cn)))
        _openssl("smime", "-sign", "-text", "-in", f"{d}/permissions.xml", "-out", f"{d}/permissions.p7s",
                 "-signer", ca_cert, "-inkey", ca_key, cwd=root)
        for src, dst in ((ca_cert, "identity_ca.cert.pem"), (ca_cert, "permissions_ca.cert.pem"),
                         ("enclaves/governance.p7s", "governance.p7s")):
            shutil.copy(os.path.join(root, src), os.path.join(root, d, dst))
    return root


def secure_env(env: dict, keystore: str, strategy: str = "Enforce", enclave: str | None = None) -> dict:
    out = dict(env, ROS_SECURITY_ENABLE="true", ROS_SECURITY_STRATEGY=strategy, ROS_SECURITY_KEYSTORE=keystore)
    if enclave:
        out["ROS_SECURITY_ENCLAVE_OVERRIDE"] = enclave
    return out


def _secured_server(nodes, env, keystore):
    """A reliability_1 in enclave SERVER_ENCLAVE; (process, served?)."""
    p = nodes("reliability_node", env=secure_env(env, keystore, enclave=SERVER_ENCLAVE), name="reliability_1",
              wait=False)
    try:
        p.wait_for_line(r"\]: serving |error: ", timeout=60)
    except RuntimeError:  # exited before a matching line
        pass
    return p, any("]: serving " in line for line in p.lines)


def _the_one_line(p) -> str:
    errors = [line for line in p.lines if ": error: " in line]
    assert len(errors) == 1, p.output
    return errors[0]


@pytest.fixture
def keystore(tmp_path):
    return make_keystore(tmp_path / "keystore", [SERVER_ENCLAVE, CLIENT_ENCLAVE])


def test_security_the_middleware_cannot_honour_is_one_line_and_a_failure(ros_env, nodes, keystore):
    p, served = _secured_server(nodes, ros_env, keystore)
    if served:
        pytest.skip("this middleware has DDS Security: test_only_enrolled_participants_... applies")
    code = p.wait(timeout=30)
    # before: exit status 1 and a 20-line RCLError traceback
    assert code == 2, p.output
    line = _the_one_line(p)
    assert "security" in line and "ROS_SECURITY_KEYSTORE=" in line, line
    assert "Traceback" not in p.output and "RuntimeWarning" not in p.output, p.output


def test_an_enclave_missing_from_the_keystore_is_one_line(ros_env, nodes, keystore):
    p = nodes("reliability_node", env=secure_env(ros_env, keystore, enclave="/flexrbo/nobody"), name="reliability_1",
              wait=False)
    assert p.wait(timeout=30) == 2, p.output
    line = _the_one_line(p)
    assert "enclaves/flexrbo/nobody" in line and "does not exist" in line, line
    assert "Traceback" not in p.output


def test_only_enrolled_participants_see_and_call_the_services(ros_env, nodes, keystore):
    p, served = _secured_server(nodes, ros_env, keystore)
    if not served:
        p.wait(timeout=30)
        pytest.skip(f"no DDS Security in this middleware: {_the_one_line(p).split('error: ', 1)[-1][:300]}")
    design = ["--design", "2e-5", "0.002", "0.028", "--server", "reliability_1", "--timeout", "15"]
    enrolled = nodes.run(cli_argv("call", "designs", *design), env=secure_env(ros_env, keystore, enclave=CLIENT_ENCLAVE),
                         name="enrolled")
    assert enrolled.wait(timeout=60) == 0, enrolled.output
    stranger = nodes.run(cli_argv("call", "designs", *design), env=ros_env, name="stranger")
    assert stranger.wait(timeout=60) == 3 and "no reliability server" in stranger.output, stranger.output
