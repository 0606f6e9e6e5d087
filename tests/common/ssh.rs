//! A russh client of `sorter serve` on loopback: included with `#[path]` by tests/serve.rs,
//! tests/serve_memory.rs and the examples, so that their visitors connect and log in alike.

use russh::client;
use russh::keys::{PrivateKey, PrivateKeyWithHashAlg, ssh_key};
use std::net::SocketAddr;
use std::sync::Arc;

/// Trusts the server's key (loopback only).
pub struct Trust;

impl client::Handler for Trust {
    type Error = russh::Error;

    async fn check_server_key(
        &mut self,
        _key: &russh::keys::PublicKeyOrCertificate,
    ) -> Result<bool, Self::Error> {
        Ok(true)
    }
}

/// A visitor's key, the same for the same seed.
pub fn key(seed: u8) -> PrivateKey {
    PrivateKey::from(ssh_key::private::Ed25519Keypair::from_seed(&[seed; 32]))
}

/// Connects (from `from`, an address of the loopback range, when given) without logging in.
pub async fn connect(
    addr: SocketAddr,
    from: Option<&str>,
    config: client::Config,
) -> Result<client::Handle<Trust>, String> {
    let stream = match from {
        Some(ip) => {
            let socket = tokio::net::TcpSocket::new_v4().unwrap();
            socket.bind(format!("{ip}:0").parse().unwrap()).unwrap();
            socket.connect(addr).await.map_err(|e| e.to_string())?
        }
        None => tokio::net::TcpStream::connect(addr)
            .await
            .map_err(|e| e.to_string())?,
    };
    stream
        .set_nodelay(config.nodelay)
        .map_err(|e| e.to_string())?;
    client::connect_stream(Arc::new(config), stream, Trust)
        .await
        .map_err(|e| e.to_string())
}

/// Connects as [`connect`] does and logs in as `user` with `key`.
pub async fn login(
    addr: SocketAddr,
    from: Option<&str>,
    user: &str,
    key: &PrivateKey,
    config: client::Config,
) -> Result<client::Handle<Trust>, String> {
    let mut handle = connect(addr, from, config).await?;
    let auth = handle
        .authenticate_publickey(
            user,
            PrivateKeyWithHashAlg::new(Arc::new(key.clone()), None),
        )
        .await
        .map_err(|e| e.to_string())?;
    if auth.success() {
        Ok(handle)
    } else {
        Err(format!("refused: {auth:?}"))
    }
}

/// Starts the app on `channel` as `ssh -t` does: a terminal of `term`, `columns` x
/// `rows`, then the shell request.
pub async fn terminal(
    channel: &russh::Channel<client::Msg>,
    term: &str,
    columns: u32,
    rows: u32,
) -> Result<(), russh::Error> {
    channel
        .request_pty(true, term, columns, rows, 0, 0, &[])
        .await?;
    channel.request_shell(true).await
}

/// The app on a new channel of `handle` (an `xterm-256color` terminal of 100x30), once its
/// first frame came. (tests/serve.rs reads its frames through a screen of its own.)
#[allow(dead_code)]
pub async fn app(handle: &client::Handle<Trust>) -> Result<russh::Channel<client::Msg>, String> {
    let mut channel = handle
        .channel_open_session()
        .await
        .map_err(|e| e.to_string())?;
    terminal(&channel, "xterm-256color", 100, 30)
        .await
        .map_err(|e| e.to_string())?;
    loop {
        match channel.wait().await {
            Some(russh::ChannelMsg::Data { .. }) => return Ok(channel),
            Some(_) => {}
            None => return Err("closed before the first frame".into()),
        }
    }
}
