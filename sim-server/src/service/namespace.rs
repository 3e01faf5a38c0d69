//! The iceoryx2 configuration of this user's servers: the per-user root path and file prefix of
//! `protocol::messages::IpcNamespace`, set in code (iceoryx2 would otherwise read a config file
//! relative to the working directory).

use iceoryx2::prelude::*;
use protocol::messages::IpcNamespace;
use std::os::unix::fs::MetadataExt;

/// The effective uid of this process (the owner of the files it creates).
pub fn effective_uid() -> u32 {
    // SAFETY: geteuid takes no arguments, touches no memory of ours and cannot fail (POSIX).
    unsafe { libc::geteuid() }
}

/// The namespace of the current user.
pub fn current() -> IpcNamespace {
    IpcNamespace::for_uid(effective_uid())
}

/// An iceoryx2 config whose files all go to `ns`; refuses a root directory that another user
/// made (it would be theirs to read, or would lock us out with an opaque iceoryx2 error).
pub fn config_for(ns: &IpcNamespace) -> Result<Config, String> {
    if let Ok(meta) = std::fs::metadata(&ns.root_path) {
        let uid = effective_uid();
        if meta.uid() != uid {
            return Err(format!(
                "the iceoryx2 directory {} belongs to uid {}, not to this user (uid {uid}): remove it, it is not this user's",
                ns.root_path,
                meta.uid()
            ));
        }
    }
    let mut config = Config::default();
    let root = iceoryx2::prelude::Path::new(ns.root_path.as_bytes())
        .map_err(|e| format!("bad iceoryx2 root path {}: {e:?}", ns.root_path))?;
    config.global.set_root_path(&root);
    config.global.prefix = FileName::new(ns.prefix.as_bytes())
        .map_err(|e| format!("bad iceoryx2 prefix {}: {e:?}", ns.prefix))?;
    Ok(config)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_config_carries_the_users_root_and_prefix() {
        let ns = current();
        let config = config_for(&ns).unwrap();
        assert_eq!(config.global.root_path().to_string(), ns.root_path);
        assert_eq!(config.global.prefix.to_string(), ns.prefix);
    }

    #[test]
    fn another_users_root_directory_is_refused_naming_its_owner() {
        // `/` belongs to root: as root the check passes, as anyone else it must name uid 0.
        let ns = IpcNamespace {
            root_path: "/".into(),
            prefix: "iox2_test_".into(),
        };
        match config_for(&ns) {
            Ok(_) => assert_eq!(effective_uid(), 0),
            Err(e) => assert!(e.contains("belongs to uid 0"), "{e}"),
        }
    }
}
