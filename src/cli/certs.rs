//! A cluster's TLS material, made by `actaim cluster init`: a private CA
//! and the coordinator's certificate, signed by it, for the names workers
//! and the trainer dial. The CA's key signs once and is then dropped: no
//! one holding the secrets folder can mint another coordinator. Rotating
//! means removing the three files and running `cluster init` again.

use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};

/// How long the CA and the coordinator's certificate are valid.
const VALID_DAYS: i64 = 3650;

/// The names a coordinator is reached under by default: compose's service
/// name, the Kubernetes Service in namespace `actaim` (deploy/k8s), and
/// loopback for the container's own health check.
pub const DEFAULT_NAMES: [&str; 6] = [
    "coordinator",
    "coordinator.actaim",
    "coordinator.actaim.svc",
    "coordinator.actaim.svc.cluster.local",
    "localhost",
    "127.0.0.1",
];

/// PEM texts of a new CA certificate and a coordinator certificate and key.
pub struct ClusterTls {
    /// The CA's certificate: what clients trust (`--tls-ca`).
    pub ca_crt: String,
    /// The coordinator's certificate (`--tls-cert`).
    pub tls_crt: String,
    /// The coordinator's private key (`--tls-key`).
    pub tls_key: String,
}

/// A new CA and a coordinator certificate for `names` (DNS names or IP
/// addresses).
pub fn make(names: &[String]) -> anyhow::Result<ClusterTls> {
    anyhow::ensure!(
        !names.is_empty(),
        "the coordinator's certificate needs a name"
    );
    for n in names {
        anyhow::ensure!(
            is_name(n),
            "certificate names: {n:?} is neither a DNS name (letters, digits, '-', '.') nor an IP address"
        );
    }
    let now = time::OffsetDateTime::now_utc();
    // An hour back: a node whose clock is a little behind still accepts it.
    let not_before = now - time::Duration::hours(1);
    let not_after = now + time::Duration::days(VALID_DAYS);

    let mut ca = CertificateParams::new(Vec::<String>::new())?;
    // Each cluster's CA named apart: a certificate from another cluster is
    // then "UnknownIssuer", not a puzzling bad signature.
    let id: [u8; 4] = rand::random();
    let id: String = id.iter().map(|b| format!("{b:02x}")).collect();
    ca.distinguished_name
        .push(DnType::CommonName, format!("actaim cluster CA {id}"));
    ca.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    ca.not_before = not_before;
    ca.not_after = not_after;
    let ca_key = KeyPair::generate()?;
    let ca_crt = ca.self_signed(&ca_key)?.pem();
    let issuer = Issuer::new(ca, ca_key);

    let mut leaf = CertificateParams::new(names.to_vec())
        .map_err(|e| anyhow::anyhow!("certificate names {names:?}: {e}"))?;
    leaf.distinguished_name
        .push(DnType::CommonName, "actaim coordinator");
    leaf.key_usages = vec![KeyUsagePurpose::DigitalSignature];
    leaf.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth];
    leaf.use_authority_key_identifier_extension = true;
    leaf.not_before = not_before;
    leaf.not_after = not_after;
    let key = KeyPair::generate()?;
    let tls_crt = leaf.signed_by(&key, &issuer)?.pem();
    Ok(ClusterTls {
        ca_crt,
        tls_crt,
        tls_key: key.serialize_pem(),
    })
}

/// Whether `n` is an IP address or a host name a client can dial.
fn is_name(n: &str) -> bool {
    n.parse::<std::net::IpAddr>().is_ok()
        || (!n.is_empty()
            && n.len() <= 253
            && n.split('.').all(|label| {
                !label.is_empty()
                    && label.len() <= 63
                    && !label.starts_with('-')
                    && !label.ends_with('-')
                    && label.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
            }))
}
