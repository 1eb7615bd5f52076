//! The client against the simulated sensor and against hand-made peers on loopback: the
//! calibration read from the page, a stream converted exactly, the software bias, a fault
//! in the status word, lost records counted, the newest of a queue, and every failure typed:
//! a silent sensor, a page that is not there or has no calibration.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::{Read, Write};
use std::net::{IpAddr, Ipv4Addr, TcpListener, UdpSocket};
use std::time::Duration;

use msp_netft::calibration::{ForceUnit, TorqueUnit};
use msp_netft::rdt::{Command, Record, Request};
use msp_netft::{Calibration, NetFt, NetFtConfig, NetFtError, NetFtSim};

const HOST: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);

fn calibration() -> Calibration {
    Calibration {
        counts_per_force: 1_000_000.0,
        counts_per_torque: 500_000.0,
        force_unit: ForceUnit::Newton,
        torque_unit: TorqueUnit::NewtonMillimetre,
    }
}

/// A sensor and a client connected to it.
fn pair() -> (NetFtSim, NetFt) {
    let mut sensor = NetFtSim::bind(HOST, 0, 0, calibration()).unwrap();
    let (rdt_port, http_port) = sensor.ports();
    let client = std::thread::spawn(move || {
        NetFt::connect(
            HOST,
            NetFtConfig {
                rdt_port,
                http_port,
                timeout: Duration::from_millis(500),
            },
        )
    });
    while !sensor.streaming() {
        sensor.poll();
        std::thread::sleep(Duration::from_micros(200));
    }
    (sensor, client.join().unwrap().unwrap())
}

#[test]
fn a_stream_arrives_converted_in_order_with_nothing_lost() {
    let (mut sensor, mut client) = pair();
    assert_eq!(client.calibration(), &calibration());
    for k in 0..1000 {
        let x = f64::from(k) * 1e-3;
        sensor.publish(&[x, -x, 2.0 * x, 0.0, x, 0.0]).unwrap();
        let s = client.read().unwrap();
        assert_eq!(s.record.rdt_sequence, k as u32 + 1);
        assert_eq!(s.record.ft_sequence, k as u32 + 1);
        assert!(s.healthy());
        // Counts are whole: within half a count of the wrench sent (1e-6 N, 2e-6 N mm).
        let want = [x, -x, 2.0 * x, 0.0, x, 0.0];
        for (i, (got, w)) in s.wrench.iter().zip(want).enumerate() {
            let count = if i < 3 { 1e-6 } else { 1e-3 / 500_000.0 };
            assert!(
                (got - w).abs() <= 0.5 * count + 1e-15,
                "{k} {i}: {got} vs {w}"
            );
        }
    }
    assert_eq!(client.lost(), 0);
    assert_eq!(sensor.sent(), 1000);
}

#[test]
fn the_bias_zeroes_the_current_load_and_a_fault_shows_in_the_status() {
    let (mut sensor, mut client) = pair();
    sensor.publish(&[1.0, 2.0, 3.0, 0.0, 0.0, 0.0]).unwrap();
    assert_eq!(client.read().unwrap().wrench[..3], [1.0, 2.0, 3.0]);
    client.bias().unwrap();
    std::thread::sleep(Duration::from_millis(5));
    sensor.poll();
    sensor.publish(&[1.5, 2.0, 3.0, 0.0, 0.0, 0.0]).unwrap();
    assert_eq!(client.read().unwrap().wrench[..3], [0.5, 0.0, 0.0]);
    sensor.set_status(0x8000_0001);
    sensor.publish(&[1.5, 2.0, 3.0, 0.0, 0.0, 0.0]).unwrap();
    let s = client.read().unwrap();
    assert!(!s.healthy());
    assert_eq!(s.record.status, 0x8000_0001);
    // Stopped, the sensor sends nothing more and the client says it is silent.
    client.stop().unwrap();
    std::thread::sleep(Duration::from_millis(5));
    sensor.poll();
    assert!(!sensor.streaming());
    sensor.publish(&[0.0; 6]).unwrap();
    assert!(matches!(
        client.read(),
        Err(NetFtError::Silent { timeout_ms: 500 })
    ));
}

#[test]
fn the_newest_of_a_queue_is_taken_and_gaps_are_counted() {
    // A hand-made sensor that skips records.
    let sensor = UdpSocket::bind((HOST, 0)).unwrap();
    let port = sensor.local_addr().unwrap().port();
    let mut client = NetFt::with_calibration(
        HOST,
        NetFtConfig {
            rdt_port: port,
            http_port: 0,
            timeout: Duration::from_millis(200),
        },
        calibration(),
    )
    .unwrap();
    let mut buf = [0u8; 16];
    let (n, to) = sensor.recv_from(&mut buf).unwrap();
    assert_eq!(
        Request::decode(&buf[..n]).unwrap().command,
        Command::RealTime
    );
    for seq in [1u32, 2, 5, 6, 9] {
        let r = Record {
            rdt_sequence: seq,
            ft_sequence: seq,
            status: 0,
            counts: [i32::try_from(seq).unwrap() * 1000, 0, 0, 0, 0, 0],
        };
        sensor.send_to(&r.encode(), to).unwrap();
    }
    std::thread::sleep(Duration::from_millis(20));
    let s = client.latest().unwrap();
    assert_eq!(s.record.rdt_sequence, 9);
    assert_eq!(s.wrench[0], 9e-3);
    assert_eq!(client.lost(), 4, "3, 4, 7 and 8 never came");
    // A datagram that is not a record is a typed error.
    sensor.send_to(&[1, 2, 3], to).unwrap();
    assert!(matches!(
        client.read(),
        Err(NetFtError::Length { len: 3, .. })
    ));
}

/// A web server that answers one request with `reply`.
fn page(reply: &'static str) -> u16 {
    let l = TcpListener::bind((HOST, 0)).unwrap();
    let port = l.local_addr().unwrap().port();
    std::thread::spawn(move || {
        let (mut s, _) = l.accept().unwrap();
        // The whole request, then the reply, then the end of the connection (closing with the
        // request unread would reset it and lose the reply).
        let mut req = Vec::new();
        let mut chunk = [0u8; 1024];
        while !req.windows(4).any(|w| w == b"\r\n\r\n") {
            let n = s.read(&mut chunk).unwrap();
            if n == 0 {
                return;
            }
            req.extend_from_slice(&chunk[..n]);
        }
        s.write_all(reply.as_bytes()).unwrap();
        s.shutdown(std::net::Shutdown::Write).unwrap();
        let _ = s.read_to_end(&mut req);
    });
    port
}

#[test]
fn a_missing_page_or_calibration_and_a_sensor_that_is_not_there_are_typed_errors() {
    let config = |http_port| NetFtConfig {
        rdt_port: 1,
        http_port,
        timeout: Duration::from_millis(300),
    };
    let e = NetFt::connect(HOST, config(page("HTTP/1.0 404 Not Found\r\n\r\nno"))).unwrap_err();
    assert!(
        matches!(&e, NetFtError::Http { status_line, .. } if status_line.contains("404")),
        "{e}"
    );
    let e = NetFt::connect(
        HOST,
        config(page(
            "HTTP/1.0 200 OK\r\n\r\n<netft><cfgcpf>1000000</cfgcpf><scfgfu>N</scfgfu><scfgtu>Nm</scfgtu></netft>",
        )),
    )
    .unwrap_err();
    assert!(
        matches!(e, NetFtError::Calibration { tag: "cfgcpt", .. }),
        "{e}"
    );
    // Nothing listens on the web port.
    let closed = TcpListener::bind((HOST, 0)).unwrap();
    let port = closed.local_addr().unwrap().port();
    drop(closed);
    assert!(matches!(
        NetFt::connect(HOST, config(port)),
        Err(NetFtError::Io(_))
    ));
}
