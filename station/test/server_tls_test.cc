// `station serve --tls-cert --tls-key`: HTTPS and WSS on one port, with a certificate made at
// test time by the openssl tool and checked by the client as a browser would (chain and name).

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <string>

#include <boost/asio.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <nlohmann/json.hpp>

#include "base/station_process.h"
#include "net/ws_client.h"

namespace tra::station {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace fs = std::filesystem;
using tcp = asio::ip::tcp;
using nlohmann::json;

class ServerTlsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fresh_dir("server-tls");
    cert_ = dir_ / "cert.pem";
    key_ = dir_ / "key.pem";
    const auto [status, output] = run_command(
        "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost -addext "
        "subjectAltName=DNS:localhost,IP:127.0.0.1 -keyout " + key_.string() + " -out " + cert_.string());
    ASSERT_EQ(status, 0) << output;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // a client context that trusts only the test's certificate and checks the name in it
  asio::ssl::context client_context() const {
    asio::ssl::context context(asio::ssl::context::tls_client);
    context.load_verify_file(cert_.string());
    context.set_verify_mode(asio::ssl::verify_peer);
    return context;
  }

  fs::path dir_, cert_, key_;
};

TEST_F(ServerTlsTest, HealthOverHttpsAndAFrameOverWss) {
  StationProcess station(STATION_BINARY, {"--scene", "drawer", "--recordings", (dir_ / "rec").string(),
                                          "--stream-size", "160x120", "--tls-cert", cert_.string(),
                                          "--tls-key", key_.string()});
  EXPECT_NE(station.output().find("listening on https://"), std::string::npos) << station.output();
  const std::string port = std::to_string(station.port());
  asio::io_context io;
  asio::ssl::context context = client_context();

  {  // GET /api/health over HTTPS
    beast::ssl_stream<beast::tcp_stream> stream(io, context);
    stream.set_verify_callback(asio::ssl::host_name_verification("localhost"));
    ASSERT_TRUE(SSL_set_tlsext_host_name(stream.native_handle(), "localhost"));
    beast::get_lowest_layer(stream).expires_after(std::chrono::seconds(20));
    beast::get_lowest_layer(stream).connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), station.port()));
    stream.handshake(asio::ssl::stream_base::client);
    http::request<http::empty_body> request{http::verb::get, "/api/health", 11};
    request.set(http::field::host, "localhost:" + port);
    http::write(stream, request);
    beast::flat_buffer buffer;
    http::response<http::string_body> response;
    http::read(stream, buffer, response);
    EXPECT_EQ(response.result_int(), 200u) << response.body();
    const json health = json::parse(response.body());
    EXPECT_TRUE(health["ok"].get<bool>());
    beast::error_code ignored;
    stream.shutdown(ignored);
  }

  {  // a frame over WSS, from a page of the station's own https origin
    websocket::stream<beast::ssl_stream<beast::tcp_stream>> ws(io, context);
    ws.next_layer().set_verify_callback(asio::ssl::host_name_verification("localhost"));
    ASSERT_TRUE(SSL_set_tlsext_host_name(ws.next_layer().native_handle(), "localhost"));
    beast::get_lowest_layer(ws).expires_after(std::chrono::seconds(20));
    beast::get_lowest_layer(ws).connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), station.port()));
    ws.next_layer().handshake(asio::ssl::stream_base::client);
    beast::get_lowest_layer(ws).expires_never();
    ws.set_option(websocket::stream_base::timeout::suggested(beast::role_type::client));
    ws.set_option(websocket::stream_base::decorator([&](websocket::request_type& r) {
      r.set(http::field::origin, "https://localhost:" + port);
    }));
    ws.handshake("localhost:" + port, "/ws");
    bool framed = false;
    for (int i = 0; i < 50 && !framed; ++i) {
      beast::flat_buffer buffer;
      ws.read(buffer);
      if (!ws.got_binary()) continue;
      const FrameMessage frame = parse_frame_message(beast::buffers_to_string(buffer.data()));
      if (frame.header["camera"] == "over_shoulder") {
        EXPECT_EQ(frame.header["width"], 160) << frame.header.dump();
        EXPECT_GT(frame.jpeg.size(), 100u);
        framed = true;
      }
    }
    EXPECT_TRUE(framed) << "no frame over WSS";
    beast::error_code ignored;
    ws.close(websocket::close_code::normal, ignored);
  }

  // plain HTTP to a TLS port gets no answer it could mistake for the API
  EXPECT_THROW(http_request("127.0.0.1", station.port(), "/api/health", "GET", "", {},
                            std::chrono::seconds(5)),
               std::runtime_error);
}

TEST_F(ServerTlsTest, AMissingOrHalfGivenCertificateIsRefusedNamingIt) {
  const std::string station = std::string(STATION_BINARY) + " serve --recordings " + (dir_ / "rec").string();
  const auto [half, half_output] = run_command(station + " --tls-cert " + cert_.string());
  EXPECT_EQ(half, 2) << half_output;
  EXPECT_NE(half_output.find("--tls-cert and --tls-key: give both or neither"), std::string::npos)
      << half_output;
  const auto [missing, missing_output] =
      run_command(station + " --tls-cert " + (dir_ / "nope.pem").string() + " --tls-key " + key_.string());
  EXPECT_EQ(missing, 2) << missing_output;
  EXPECT_NE(missing_output.find("--tls-cert '" + (dir_ / "nope.pem").string() + "'"), std::string::npos)
      << missing_output;
}

}  // namespace
}  // namespace tra::station
