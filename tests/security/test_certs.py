"""The keystore: a CA, one certificate per identity, keys private, rotation by reissue."""
from __future__ import annotations

import stat

import pytest
from cryptography import x509
from cryptography.x509.oid import NameOID

from binpick.errors import ConfigError
from binpick.security.certs import Keystore, init_keystore, issue
from binpick.security.identities import IDENTITIES


def _cert(path) -> x509.Certificate:
    return x509.load_pem_x509_certificate(path.read_bytes())


def test_init_makes_one_certificate_per_identity_signed_by_the_cell_ca(tmp_path):
    store = init_keystore(tmp_path / "ks", router_hosts=("127.0.0.1", "10.77.0.1", "localhost"))
    ca = _cert(store.ca_cert)
    for name in IDENTITIES:
        cert = _cert(store.cert(name))
        cert.verify_directly_issued_by(ca)   # raises if not signed by the cell CA
        assert cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == name
        assert stat.S_IMODE(store.key(name).stat().st_mode) == 0o600
    assert stat.S_IMODE(store.ca_key.stat().st_mode) == 0o600
    san = _cert(store.cert("router")).extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert {str(a) for a in san.get_values_for_type(x509.IPAddress)} == {"127.0.0.1", "10.77.0.1"}
    assert san.get_values_for_type(x509.DNSName) == ["localhost"]


def test_init_refuses_to_replace_a_ca_and_issue_rotates_one_identity(tmp_path):
    store = init_keystore(tmp_path / "ks")
    with pytest.raises(ConfigError, match="already has a CA"):
        init_keystore(tmp_path / "ks")
    old_serial, old_key = _cert(store.cert("viewer")).serial_number, store.key("viewer").read_bytes()
    issue(store, "viewer")
    new = _cert(store.cert("viewer"))
    assert new.serial_number != old_serial and store.key("viewer").read_bytes() != old_key
    new.verify_directly_issued_by(_cert(store.ca_cert))


def test_a_missing_identity_is_named(tmp_path):
    store = init_keystore(tmp_path / "ks")
    store.key("vision").unlink()
    with pytest.raises(ConfigError, match="vision.key is missing"):
        Keystore(store.root).check("vision")
    with pytest.raises(ValueError, match="unknown identity"):
        store.cert("stranger")
