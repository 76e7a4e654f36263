"""A cell's keystore: its own certificate authority and one key pair and certificate per identity.

Layout of a keystore folder (``binpick certs init DIR``)::

    ca.pem            the cell CA's certificate: every session trusts it, and only it
    ca.key            the CA's private key: only needed to issue or rotate certificates
    <identity>.pem    the identity's certificate, CN = the identity's name, signed by the CA
    <identity>.key    its private key (PKCS#8, mode 0600)

Keys are ECDSA P-256 (rustls, under Zenoh's TLS link, takes them; small and fast to handshake).
The router's certificate names the addresses it listens on (subject alternative names), so
sessions check they reached the cell's router and not just any holder of a cell certificate.
"""
from __future__ import annotations

import datetime as dt
import ipaddress
import os
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from binpick.errors import ConfigError
from binpick.security.identities import IDENTITIES, check_identity

CA_NAME = "ca"
DEFAULT_ROUTER_HOSTS: tuple[str, ...] = ("127.0.0.1", "localhost")
CA_DAYS = 3650
CERT_DAYS = 365


@dataclass(frozen=True)
class Keystore:
    """Paths into a keystore folder; nothing is read until a file is needed."""

    root: Path

    @property
    def ca_cert(self) -> Path:
        return self.root / f"{CA_NAME}.pem"

    @property
    def ca_key(self) -> Path:
        return self.root / f"{CA_NAME}.key"

    def cert(self, identity: str) -> Path:
        return self.root / f"{check_identity(identity)}.pem"

    def key(self, identity: str) -> Path:
        return self.root / f"{check_identity(identity)}.key"

    def check(self, identity: str) -> None:
        """Raise :class:`ConfigError` unless the CA certificate and ``identity``'s pair are there."""
        for path in (self.ca_cert, self.cert(identity), self.key(identity)):
            if not path.is_file():
                raise ConfigError(f"keystore {self.root}: {path.name} is missing (binpick certs init {self.root})")


def _name(common_name: str, cell: str) -> x509.Name:
    return x509.Name([
        x509.NameAttribute(NameOID.ORGANIZATION_NAME, "binpick"),
        x509.NameAttribute(NameOID.ORGANIZATIONAL_UNIT_NAME, cell),
        x509.NameAttribute(NameOID.COMMON_NAME, common_name),
    ])


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    data = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption())
    # created 0600 from the start: a private key is never world-readable, not even for a moment
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.chmod(path, 0o600)


def _write_cert(path: Path, cert: x509.Certificate) -> None:
    path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))


def _load_ca(store: Keystore) -> tuple[x509.Certificate, ec.EllipticCurvePrivateKey]:
    if not store.ca_key.is_file():
        raise ConfigError(f"keystore {store.root}: the CA's private key {store.ca_key.name} is not there; "
                          "certificates are issued where it is kept")
    cert = x509.load_pem_x509_certificate(store.ca_cert.read_bytes())
    key = serialization.load_pem_private_key(store.ca_key.read_bytes(), password=None)
    return cert, key


def _san(hosts: tuple[str, ...]) -> x509.SubjectAlternativeName:
    names: list[x509.GeneralName] = []
    for host in hosts:
        try:
            names.append(x509.IPAddress(ipaddress.ip_address(host)))
        except ValueError:
            names.append(x509.DNSName(host))
    return x509.SubjectAlternativeName(names)


def make_ca(store: Keystore, cell: str = "cell0", days: int = CA_DAYS) -> None:
    """A new self-signed cell CA in ``store`` (replaces any CA there: every certificate must be reissued)."""
    store.root.mkdir(parents=True, exist_ok=True)
    key = ec.generate_private_key(ec.SECP256R1())
    now = dt.datetime.now(dt.timezone.utc)
    name = _name(f"binpick {cell} CA", cell)
    cert = (
        x509.CertificateBuilder()
        .subject_name(name).issuer_name(name).public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5)).not_valid_after(now + dt.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True, content_commitment=False,
                                     key_encipherment=False, data_encipherment=False, key_agreement=False,
                                     encipher_only=False, decipher_only=False), critical=True)
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
        .sign(key, hashes.SHA256())
    )
    _write_key(store.ca_key, key)
    _write_cert(store.ca_cert, cert)


def issue(store: Keystore, identity: str, hosts: tuple[str, ...] = (), days: int = CERT_DAYS) -> Path:
    """A new key pair and certificate for ``identity``, signed by the store's CA (rotation: run it again).

    ``hosts``: addresses and names the identity is reached at (the router's listen addresses)."""
    check_identity(identity)
    ca_cert, ca_key = _load_ca(store)
    cell = ca_cert.subject.get_attributes_for_oid(NameOID.ORGANIZATIONAL_UNIT_NAME)[0].value
    key = ec.generate_private_key(ec.SECP256R1())
    now = dt.datetime.now(dt.timezone.utc)
    builder = (
        x509.CertificateBuilder()
        .subject_name(_name(identity, cell)).issuer_name(ca_cert.subject).public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(min(now + dt.timedelta(days=days), ca_cert.not_valid_after_utc))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=False, crl_sign=False, content_commitment=False,
                                     key_encipherment=False, data_encipherment=False, key_agreement=False,
                                     encipher_only=False, decipher_only=False), critical=True)
        # every session is a TLS client of its router; routers also accept (and, between hosts, open) links
        .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.CLIENT_AUTH, ExtendedKeyUsageOID.SERVER_AUTH]), critical=False)
        .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False)
        .add_extension(_san(tuple(hosts) or (identity,)), critical=False)
    )
    cert = builder.sign(ca_key, hashes.SHA256())
    _write_key(store.key(identity), key)
    _write_cert(store.cert(identity), cert)
    return store.cert(identity)


# identities that accept links: the router, and the emulator (or drive bridge), which listens for the
# controller's direct real-time link (binpick.security.session.peer_settings); their certificates
# name the addresses they are reached at
LISTENERS = ("router", "sim")


def init_keystore(root: Path | str, cell: str = "cell0", router_hosts: tuple[str, ...] = DEFAULT_ROUTER_HOSTS,
                  force: bool = False) -> Keystore:
    """A CA and every identity of :data:`IDENTITIES` in ``root``; refuses to overwrite a CA unless ``force``."""
    store = Keystore(Path(root))
    if store.ca_cert.exists() and not force:
        raise ConfigError(f"keystore {store.root} already has a CA ({store.ca_cert.name}); "
                          "--force replaces it and every certificate")
    make_ca(store, cell)
    for identity in IDENTITIES:
        issue(store, identity, hosts=tuple(router_hosts) if identity in LISTENERS else ())
    return store


def describe(store: Keystore) -> list[str]:
    """One line per certificate in the store: subject CN, issuer check, expiry, addresses."""
    lines = []
    ca = x509.load_pem_x509_certificate(store.ca_cert.read_bytes()) if store.ca_cert.is_file() else None
    for name in (CA_NAME, *IDENTITIES):
        path = store.root / f"{name}.pem"
        if not path.is_file():
            lines.append(f"{name}: missing")
            continue
        cert = x509.load_pem_x509_certificate(path.read_bytes())
        cn = cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value
        signed = ca is not None and cert.issuer == ca.subject
        try:
            san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
            where = ", ".join([str(v) for v in san.get_values_for_type(x509.IPAddress)] + san.get_values_for_type(x509.DNSName))
        except x509.ExtensionNotFound:
            where = ""
        key = (store.root / f"{name}.key")
        key_note = "" if not key.exists() else f", key mode {oct(key.stat().st_mode & 0o777)}"
        lines.append(f"{name}: CN={cn}, {'signed by the cell CA' if signed else 'NOT signed by this CA'}, "
                     f"valid until {cert.not_valid_after_utc:%Y-%m-%d}{', hosts ' + where if where else ''}{key_note}")
    return lines
