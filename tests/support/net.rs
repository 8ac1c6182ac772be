//! Loopback ports for tests that start servers.

/// A loopback port whose next port is free too (a Groot2 publisher binds both: REP and PUB).
pub fn free_port_pair() -> u16 {
    for _ in 0..200 {
        let a = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let p = a.local_addr().unwrap().port();
        if p < u16::MAX && std::net::TcpListener::bind(("127.0.0.1", p + 1)).is_ok() {
            return p;
        }
    }
    panic!("no two free consecutive loopback ports");
}
