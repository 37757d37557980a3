//! Store URLs: a plain folder, `file:///abs/dir`, or `s3://bucket/prefix`,
//! and the S3 settings that go with them.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Where a store's objects lie.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    /// A local (or mounted) folder, absolute.
    Folder(PathBuf),
    /// A bucket of an S3-compatible store, and a key prefix inside it
    /// (no leading or trailing `/`; empty for the bucket's root).
    S3 {
        /// The bucket.
        bucket: String,
        /// The key prefix.
        prefix: String,
    },
}

impl Location {
    /// Parses a store URL. A string without a scheme is a folder, relative
    /// to the current directory.
    ///
    /// # Errors
    /// [`Error::BadUrl`] for another scheme, a relative `file://` path, a
    /// missing bucket, or a folder whose absolute path cannot be found.
    pub fn parse(text: &str) -> Result<Self> {
        let bad = |reason: &str| Error::BadUrl {
            url: text.to_owned(),
            reason: reason.to_owned(),
        };
        if text.is_empty() {
            return Err(bad("empty"));
        }
        let Some((scheme, _)) = text.split_once("://") else {
            return Ok(Self::Folder(
                absolute(Path::new(text)).map_err(|e| bad(&e))?,
            ));
        };
        match scheme {
            "file" => {
                let url = url::Url::parse(text).map_err(|e| bad(&e.to_string()))?;
                let path = url
                    .to_file_path()
                    .map_err(|()| bad("a file:// URL needs an absolute path (file:///abs/dir)"))?;
                Ok(Self::Folder(path))
            }
            "s3" => {
                let rest = &text["s3://".len()..];
                let (bucket, prefix) = rest.split_once('/').unwrap_or((rest, ""));
                if bucket.is_empty() {
                    return Err(bad("no bucket (s3://bucket/prefix)"));
                }
                Ok(Self::S3 {
                    bucket: bucket.to_owned(),
                    prefix: prefix.trim_matches('/').to_owned(),
                })
            }
            other => Err(bad(&format!(
                "unknown scheme {other}:// (use a folder, file:// or s3://)"
            ))),
        }
    }

    /// The canonical URL: `file:///abs/dir` or `s3://bucket[/prefix]`, no
    /// trailing `/`.
    #[must_use]
    pub fn url(&self) -> String {
        match self {
            Self::Folder(p) => url::Url::from_file_path(p).map_or_else(
                |()| format!("file://{}", p.display()),
                |u| u.to_string().trim_end_matches('/').to_owned(),
            ),
            Self::S3 { bucket, prefix } if prefix.is_empty() => format!("s3://{bucket}"),
            Self::S3 { bucket, prefix } => format!("s3://{bucket}/{prefix}"),
        }
    }
}

fn absolute(p: &Path) -> std::result::Result<PathBuf, String> {
    std::path::absolute(p).map_err(|e| format!("finding the absolute path: {e}"))
}

/// How to reach an S3-compatible store. Anything left `None` comes from the
/// standard `AWS_*` environment variables (`AWS_ENDPOINT_URL` or
/// `AWS_ENDPOINT`, `AWS_ALLOW_HTTP`, `AWS_REGION`, `AWS_ACCESS_KEY_ID`,
/// `AWS_SECRET_ACCESS_KEY`, `AWS_SESSION_TOKEN`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct S3Options {
    /// e.g. `http://127.0.0.1:8333` for a SeaweedFS gateway.
    pub endpoint: Option<String>,
    /// Allow plain `http://` endpoints.
    pub allow_http: bool,
    /// The region (default: the environment's, else `us-east-1`).
    pub region: Option<String>,
    /// Access key id and secret, for programs that hold them (the CLI
    /// takes them from the environment only, never from flags).
    pub credentials: Option<(String, String)>,
}

impl S3Options {
    /// The endpoint in effect, for messages.
    #[must_use]
    pub fn effective_endpoint(&self) -> String {
        self.endpoint
            .clone()
            .or_else(|| std::env::var("AWS_ENDPOINT_URL").ok())
            .or_else(|| std::env::var("AWS_ENDPOINT").ok())
            .unwrap_or_else(|| "the AWS default endpoint".to_owned())
    }
}

/// Splits an object URL into its store's URL and the object's name (the
/// last path segment).
///
/// # Errors
/// [`Error::BadUrl`] if there is no name.
pub fn split_object_url(url: &str) -> Result<(String, String)> {
    let no_name = || Error::BadUrl {
        url: url.to_owned(),
        reason: "no object name after the store".to_owned(),
    };
    let trimmed = url.trim_end_matches('/');
    if let Some(at) = trimmed.find("://") {
        let rest = &trimmed[at + 3..];
        let (root, name) = rest.rsplit_once('/').ok_or_else(no_name)?;
        if name.is_empty() || (root.is_empty() && !trimmed.starts_with("file:")) {
            return Err(no_name());
        }
        return Ok((format!("{}{root}", &trimmed[..at + 3]), name.to_owned()));
    }
    let p = Path::new(trimmed);
    match (p.parent(), p.file_name()) {
        (Some(dir), Some(name)) => Ok((
            if dir.as_os_str().is_empty() {
                ".".to_owned()
            } else {
                dir.display().to_string()
            },
            name.to_string_lossy().into_owned(),
        )),
        _ => Err(no_name()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_parse_to_folders_and_buckets() {
        assert_eq!(
            Location::parse("file:///data/shards").unwrap(),
            Location::Folder("/data/shards".into())
        );
        let l = Location::parse("s3://actaim/campaigns/a/").unwrap();
        assert_eq!(
            l,
            Location::S3 {
                bucket: "actaim".into(),
                prefix: "campaigns/a".into()
            }
        );
        assert_eq!(l.url(), "s3://actaim/campaigns/a");
        assert_eq!(Location::parse("s3://b").unwrap().url(), "s3://b");
        assert_eq!(
            Location::parse("/data/shards").unwrap().url(),
            "file:///data/shards"
        );
        match Location::parse("runs/x").unwrap() {
            Location::Folder(p) => assert!(p.is_absolute() && p.ends_with("runs/x")),
            other => panic!("{other:?}"),
        }
        for bad in ["", "s3://", "gs://b/p", "file://relative/dir"] {
            let e = Location::parse(bad).unwrap_err().to_string();
            assert!(e.contains("not a shard store"), "{bad}: {e}");
        }
    }

    #[test]
    fn object_urls_split_into_store_and_name() {
        assert_eq!(
            split_object_url("s3://b/p/q/x.mcap").unwrap(),
            ("s3://b/p/q".to_owned(), "x.mcap".to_owned())
        );
        assert_eq!(
            split_object_url("s3://b/x.mcap").unwrap(),
            ("s3://b".to_owned(), "x.mcap".to_owned())
        );
        assert_eq!(
            split_object_url("file:///d/x.mcap").unwrap(),
            ("file:///d".to_owned(), "x.mcap".to_owned())
        );
        assert_eq!(
            split_object_url("runs/default/shards/x.mcap").unwrap(),
            ("runs/default/shards".to_owned(), "x.mcap".to_owned())
        );
        assert!(split_object_url("s3://b").is_err());
    }
}
